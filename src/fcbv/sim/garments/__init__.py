"""Garments: the mesh type every part of fcbv consumes, a procedural "tops" generator and a loader.

Conventions (shared by the simulator, camera, coverage and oracle):

* metres, z up; a garment's flat rest state lies in the xy plane with its back layer at z = 0 and
  its front layer at z = ``layer_gap``, seam vertices (shared by both layers) half-way;
* the garment's collar points towards +y and its hem towards -y; "left" means the -x side as seen
  from above with the front layer up;
* faces are oriented so that normals point out of the garment: +z on the front layer, -z on the
  back layer. A ray that hits a face from its front side sees the outside of the garment.

One module a concept, each name importable from here as well:

* :mod:`~fcbv.sim.garments.mesh`: :class:`Garment`, :class:`GarmentError`, :data:`LANDMARKS`,
  :func:`validate_garment`;
* :mod:`~fcbv.sim.garments.params`: the styles, :class:`ParamRanges`, :class:`GarmentConfig`,
  :func:`split_of_id`;
* :mod:`~fcbv.sim.garments.procedural`: the generator, :func:`generate_garment`;
* :mod:`~fcbv.sim.garments.registry`: :func:`sample_params` and :class:`GarmentRegistry`, the 499
  seeded tops;
* :mod:`~fcbv.sim.garments.loader`: :func:`load_garment` (mesh files, units, flattening), with
  :class:`GarmentScaleError` and :class:`GarmentScaleWarning`;
* :mod:`~fcbv.sim.garments.remesh`: the loader's re-triangulation of a flattened mesh;
* :mod:`~fcbv.sim.garments.openings`: the openings inside a flattened outline (an open front),
  along which the re-triangulated layers are cut open.
"""

from fcbv.sim.garments.mesh import LANDMARKS, Garment, GarmentError, validate_garment
from fcbv.sim.garments.params import (
    REMESH_MODES,
    SHARED_STYLES,
    STYLES,
    UNSEEN_ONLY_STYLES,
    GarmentConfig,
    ParamRanges,
    split_of_id,
)
from fcbv.sim.garments.procedural import _split_sewn_chords  # noqa: F401 (private; tests/test_garments.py imports it from here)
from fcbv.sim.garments.procedural import generate_garment
from fcbv.sim.garments.registry import GarmentRegistry, garment_styles, sample_params
from fcbv.sim.garments.loader import GarmentScaleError, GarmentScaleWarning, load_garment

__all__ = [
    "LANDMARKS",
    "REMESH_MODES",
    "SHARED_STYLES",
    "STYLES",
    "UNSEEN_ONLY_STYLES",
    "Garment",
    "GarmentConfig",
    "GarmentError",
    "GarmentRegistry",
    "GarmentScaleError",
    "GarmentScaleWarning",
    "ParamRanges",
    "garment_styles",
    "generate_garment",
    "load_garment",
    "sample_params",
    "split_of_id",
    "validate_garment",
]
