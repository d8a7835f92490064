"""The camera's Warp kernels: shifting each environment's particles by its offset, per-environment
bounds, one ray per pixel centre, casting camera rays into the shared mesh and shading the hits.
"""

from __future__ import annotations

import warp as wp


@wp.kernel
def offset_env_positions(
    # input
    positions: wp.array(dtype=wp.vec3),
    vertex_env: wp.array(dtype=wp.int32),
    env_offset: wp.array(dtype=wp.vec3),
    # output
    shifted: wp.array(dtype=wp.vec3),
):
    """Shift every particle by its environment's offset: (P,), (P,), (B,) -> (P,)."""
    p = wp.tid()
    shifted[p] = positions[p] + env_offset[vertex_env[p]]


@wp.kernel
def accumulate_env_bounds(
    # input
    positions: wp.array(dtype=wp.vec3),
    vertex_env: wp.array(dtype=wp.int32),
    # output
    lower: wp.array(dtype=wp.vec3),
    upper: wp.array(dtype=wp.vec3),
):
    """Per-environment axis-aligned bounds: (P,), (P,) -> (B,), (B,) (pre-filled with +-inf)."""
    p = wp.tid()
    env = vertex_env[p]
    wp.atomic_min(lower, env, positions[p])
    wp.atomic_max(upper, env, positions[p])


@wp.kernel
def fill_pixel_centre_rays(
    # input
    image_width: int,
    image_height: int,
    # output
    ray_env: wp.array(dtype=wp.int32),
    ray_pixel: wp.array(dtype=wp.vec2),
):
    """One ray through each pixel centre of each environment: launch (B, H, W) -> (B*H*W,)."""
    env, row, column = wp.tid()
    r = (env * image_height + row) * image_width + column
    ray_env[r] = env
    ray_pixel[r] = wp.vec2(float(column) + 0.5, float(row) + 0.5)


@wp.kernel
def cast_camera_rays(
    # input
    mesh: wp.uint64,
    ray_env: wp.array(dtype=wp.int32),
    ray_pixel: wp.array(dtype=wp.vec2),
    env_offset: wp.array(dtype=wp.vec3),
    origin: wp.vec3,
    world_from_camera: wp.mat33,
    focal: float,
    principal: wp.vec2,
    max_depth: float,
    # output
    hit_face: wp.array(dtype=wp.int32),
    hit_bary: wp.array(dtype=wp.vec2),
    hit_front: wp.array(dtype=wp.int32),
    hit_normal: wp.array(dtype=wp.vec3),
    hit_point: wp.array(dtype=wp.vec3),
    hit_depth: wp.array(dtype=wp.float32),
):
    """Cast R camera rays, each in its own environment: (R,) rays -> (R,) hit records.

    ``hit_face`` is -1 where the ray misses the garment and sees the table (z = 0; a ray that
    never reaches it reports ``max_depth``). The direction has a unit component along the optical
    axis, so the ray parameter is the depth along it. ``hit_point`` is in the environment's own
    (un-shifted) world frame.
    """
    r = wp.tid()
    pixel = ray_pixel[r]
    direction = world_from_camera * wp.vec3((pixel[0] - principal[0]) / focal, (pixel[1] - principal[1]) / focal, 1.0)
    query = wp.mesh_query_ray(mesh, origin + env_offset[ray_env[r]], direction, max_depth)
    depth = max_depth
    if direction[2] < 0.0:
        depth = -origin[2] / direction[2]
    face = int(-1)
    front = int(1)
    normal = wp.vec3(0.0, 0.0, 1.0)
    bary = wp.vec2(0.0, 0.0)
    if query.result:
        depth = query.t
        face = query.face
        normal = query.normal
        bary = wp.vec2(query.u, query.v)
        if query.sign < 0.0:
            front = 0
    hit_face[r] = face
    hit_bary[r] = bary
    hit_front[r] = front
    hit_normal[r] = normal
    hit_point[r] = origin + depth * direction
    hit_depth[r] = depth


@wp.kernel
def shade_hits(
    # input
    ray_env: wp.array(dtype=wp.int32),
    hit_face: wp.array(dtype=wp.int32),
    hit_bary: wp.array(dtype=wp.vec2),
    hit_front: wp.array(dtype=wp.int32),
    hit_normal: wp.array(dtype=wp.vec3),
    face_indices: wp.array(dtype=wp.int32),
    canonical: wp.array(dtype=wp.vec3),
    env_outside: wp.array(dtype=wp.vec3),
    env_inside: wp.array(dtype=wp.vec3),
    table_color: wp.vec3,
    light_direction: wp.vec3,
    ambient: float,
    texture_period: float,
    texture_contrast: float,
    # output
    color: wp.array(dtype=wp.vec3),
):
    """Lambert-shaded, check-textured colour of R hit records: (R,) -> (R,) RGB in [0, 1].

    A front-side hit shows the environment's outside colour, a back-side hit its inside colour;
    the check texture is taken from the canonical (u, v) interpolated at the hit.
    """
    r = wp.tid()
    face = hit_face[r]
    if face < 0:
        table_light = ambient + (1.0 - ambient) * wp.max(light_direction[2], 0.0)
        color[r] = table_color * table_light
        return
    env = ray_env[r]
    base = env_inside[env]
    visible_normal = -hit_normal[r]
    if hit_front[r] == 1:
        base = env_outside[env]
        visible_normal = hit_normal[r]
    bary = hit_bary[r]
    uvw = (
        bary[0] * canonical[face_indices[3 * face + 0]]
        + bary[1] * canonical[face_indices[3 * face + 1]]
        + (1.0 - bary[0] - bary[1]) * canonical[face_indices[3 * face + 2]]
    )
    check_u = int(wp.floor(uvw[0] / texture_period))
    check_v = int(wp.floor(uvw[1] / texture_period))
    check = wp.abs(check_u + check_v) % 2
    texture = 1.0 - texture_contrast * float(check)
    light = ambient + (1.0 - ambient) * wp.max(wp.dot(visible_normal, light_direction), 0.0)
    color[r] = base * (texture * light)
