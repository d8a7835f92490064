"""Warp kernels of the cloth solver: small-step XPBD with Jacobi averaging.

Every kernel runs on all environments of a :class:`~fcbv.sim.batch.GarmentBatch` at once; the
particle axis ``P`` spans all environments, ``G = 2 B`` grippers (two per environment).
A particle held by a gripper has ``grasp_gripper[i] >= 0`` and is moved kinematically: the
solver treats it as infinitely heavy (zero inverse mass) while it is held. A particle of a
*frozen* environment (``grasp_gripper[i] == FROZEN``, an environment whose action is over while
others still run) does not move at all, so an environment's result never depends on how long
the other environments of its batch take.
"""

from __future__ import annotations

import warp as wp


#: ``grasp_gripper`` value of a particle whose environment is frozen.
FROZEN = wp.constant(-2)
#: ``grasp_gripper`` value of a free particle.
FREE = wp.constant(-1)


@wp.func
def effective_inv_mass(inv_mass: wp.array(dtype=float), grasp_gripper: wp.array(dtype=wp.int32), i: int):
    if grasp_gripper[i] != FREE:
        return 0.0
    return inv_mass[i]


@wp.kernel
def predict_positions(
    # input
    particle_v: wp.array(dtype=wp.vec3),
    inv_mass: wp.array(dtype=float),
    grasp_gripper: wp.array(dtype=wp.int32),
    grasp_offset: wp.array(dtype=wp.vec3),
    gripper_start: wp.array(dtype=wp.vec3),
    gripper_end: wp.array(dtype=wp.vec3),
    gripper_alpha: float,
    gravity: wp.vec3,
    velocity_decay: float,
    max_speed: float,
    dt: float,
    # output
    particle_q: wp.array(dtype=wp.vec3),
    particle_q_prev: wp.array(dtype=wp.vec3),
):
    """Explicit step of free particles and kinematic placement of held ones.

    Shapes: particle arrays ``(P,)``; gripper arrays ``(G,)``. ``gripper_alpha`` in (0, 1] is
    how far along the frame's straight gripper path this substep ends.
    """
    i = wp.tid()
    x = particle_q[i]
    particle_q_prev[i] = x
    g = grasp_gripper[i]
    if g >= 0:
        target = gripper_start[g] + (gripper_end[g] - gripper_start[g]) * gripper_alpha
        particle_q[i] = target + grasp_offset[i]
        return
    if g == FROZEN or inv_mass[i] == 0.0:
        return
    v = (particle_v[i] + gravity * dt) * velocity_decay
    speed = wp.length(v)
    if speed > max_speed:
        v = v * (max_speed / speed)
    particle_q[i] = x + v * dt


@wp.kernel
def apply_air_drag(
    # input
    particle_q: wp.array(dtype=wp.vec3),
    inv_mass: wp.array(dtype=float),
    grasp_gripper: wp.array(dtype=wp.int32),
    faces: wp.array(dtype=wp.vec3i),
    drag: float,
    dt: float,
    # output
    particle_v: wp.array(dtype=wp.vec3),
):
    """Quadratic air drag on each triangle's normal velocity, F = -drag A (v.n)|v.n| n, a third
    to each corner; the kick is capped so it never reverses the normal velocity.

    Shapes: particle arrays ``(P,)``; ``faces`` ``(F,)``. It makes a flat sheet fall slower than
    a crumpled one, which is what lets a flung garment glide down flat.
    """
    f = wp.tid()
    tri = faces[f]
    a = particle_q[tri[0]]
    b = particle_q[tri[1]]
    c = particle_q[tri[2]]
    cross = wp.cross(b - a, c - a)
    twice_area = wp.length(cross)
    if twice_area < 1.0e-12:
        return
    n = cross / twice_area
    v = (particle_v[tri[0]] + particle_v[tri[1]] + particle_v[tri[2]]) / 3.0
    vn = wp.dot(v, n)
    for k in range(3):
        i = tri[k]
        w = effective_inv_mass(inv_mass, grasp_gripper, i)
        if w > 0.0:
            fraction = wp.min(drag * 0.5 * twice_area * wp.abs(vn) * w * dt / 3.0, 1.0 / 3.0)
            wp.atomic_add(particle_v, i, n * (-vn * fraction))


@wp.kernel
def solve_distance_constraints(
    # input
    particle_q: wp.array(dtype=wp.vec3),
    inv_mass: wp.array(dtype=float),
    grasp_gripper: wp.array(dtype=wp.int32),
    constraint_pairs: wp.array(dtype=wp.vec2i),
    rest_length: wp.array(dtype=float),
    compliance: wp.array(dtype=float),
    dt: float,
    # output
    delta: wp.array(dtype=wp.vec3),
    delta_count: wp.array(dtype=float),
):
    """One XPBD projection of each distance constraint (stretch and bending), Jacobi style.

    Shapes: particle arrays ``(P,)``; constraint arrays ``(C,)``. With one iteration per
    substep the Lagrange multiplier starts at zero, so XPBD needs no multiplier storage.
    """
    c = wp.tid()
    pair = constraint_pairs[c]
    i = pair[0]
    j = pair[1]
    wi = effective_inv_mass(inv_mass, grasp_gripper, i)
    wj = effective_inv_mass(inv_mass, grasp_gripper, j)
    alpha = compliance[c] / (dt * dt)
    denom = wi + wj + alpha
    if denom == 0.0:
        return
    d = particle_q[i] - particle_q[j]
    length = wp.length(d)
    if length < 1.0e-9:
        return
    n = d / length
    dlambda = -(length - rest_length[c]) / denom
    if wi > 0.0:
        wp.atomic_add(delta, i, n * (wi * dlambda))
        wp.atomic_add(delta_count, i, 1.0)
    if wj > 0.0:
        wp.atomic_add(delta, j, n * (-wj * dlambda))
        wp.atomic_add(delta_count, j, 1.0)


@wp.kernel
def build_contact_lists(
    # input
    grid: wp.uint64,
    particle_q: wp.array(dtype=wp.vec3),
    particle_env: wp.array(dtype=wp.int32),
    env_search_radius: wp.array(dtype=float),
    ring_start: wp.array(dtype=wp.int32),
    ring_neighbors: wp.array(dtype=wp.int32),
    # output
    contact_list: wp.array2d(dtype=wp.int32),
    contact_count: wp.array(dtype=wp.int32),
):
    """Candidate self-contacts of each particle: the non-adjacent particles of the same garment
    within the search radius (contact distance plus a margin), a Verlet list reused for several
    substeps.

    Shapes: particle arrays ``(P,)``; ``env_search_radius`` ``(B,)``; ``contact_list`` ``(P, K)``;
    the one-ring of particle ``i`` is ``ring_neighbors[ring_start[i]:ring_start[i + 1]]``.
    Each list is sorted by particle index; beyond ``K`` candidates the lowest indices are kept.
    """
    i = wp.tid()
    env = particle_env[i]
    radius = env_search_radius[env]
    capacity = contact_list.shape[1]
    xi = particle_q[i]
    n = int(0)
    query = wp.hash_grid_query(grid, xi, radius, env)
    j = int(0)
    while wp.hash_grid_query_next(query, j):
        if j == i:
            continue
        if wp.length(xi - particle_q[j]) >= radius:
            continue
        adjacent = int(0)
        for k in range(ring_start[i], ring_start[i + 1]):
            if ring_neighbors[k] == j:
                adjacent = 1
        if adjacent == 1:
            continue
        # keep the list sorted by index (and, when full, the lowest indices): the contacts are
        # then summed in an order that does not depend on the grid, so an environment's result
        # does not depend on the other garments of its batch
        if n == capacity:
            if j > contact_list[i, capacity - 1]:
                continue
            n = capacity - 1
        slot = n
        while slot > 0 and contact_list[i, slot - 1] > j:
            contact_list[i, slot] = contact_list[i, slot - 1]
            slot -= 1
        contact_list[i, slot] = j
        n += 1
    contact_count[i] = n


@wp.kernel
def solve_self_collisions(
    # input
    particle_q: wp.array(dtype=wp.vec3),
    particle_q_prev: wp.array(dtype=wp.vec3),
    inv_mass: wp.array(dtype=float),
    grasp_gripper: wp.array(dtype=wp.int32),
    particle_env: wp.array(dtype=wp.int32),
    env_contact_distance: wp.array(dtype=float),
    contact_list: wp.array2d(dtype=wp.int32),
    contact_count: wp.array(dtype=wp.int32),
    friction: float,
    # output
    delta: wp.array(dtype=wp.vec3),
    delta_count: wp.array(dtype=float),
):
    """Keep non-adjacent particles of one garment at least the contact distance apart.

    Shapes: particle arrays ``(P,)``; ``env_contact_distance`` ``(B,)``; ``contact_list``
    ``(P, K)``. Each thread writes only its own particle, so every pair is resolved
    symmetrically without atomics. Friction removes part of the relative tangential
    displacement over the substep, as FleX's particle friction does.
    """
    i = wp.tid()
    wi = effective_inv_mass(inv_mass, grasp_gripper, i)
    if wi == 0.0:
        return
    radius = env_contact_distance[particle_env[i]]
    xi = particle_q[i]
    dxi = xi - particle_q_prev[i]
    correction = wp.vec3(0.0, 0.0, 0.0)
    contacts = float(0.0)
    for k in range(contact_count[i]):
        j = contact_list[i, k]
        d = xi - particle_q[j]
        dist = wp.length(d)
        if dist < radius and dist > 1.0e-9:
            wj = effective_inv_mass(inv_mass, grasp_gripper, j)
            share = wi / (wi + wj)
            n = d / dist
            depth = radius - dist
            relative = dxi - (particle_q[j] - particle_q_prev[j])
            tangential = relative - n * wp.dot(relative, n)
            t_len = wp.length(tangential)
            slip = wp.vec3(0.0, 0.0, 0.0)
            # no friction against held particles: it would glue free cloth to the gripper
            if t_len > 0.0 and wj > 0.0:
                slip = tangential * (wp.min(friction * depth / t_len, 1.0) * share)
            correction = correction + n * (depth * share) - slip
            contacts = contacts + 1.0
    if contacts > 0.0:
        delta[i] = delta[i] + correction
        delta_count[i] = delta_count[i] + contacts


@wp.func
def tether_limit(
    x: wp.vec3,
    i: int,
    particle_q: wp.array(dtype=wp.vec3),
    tether_anchor: wp.array2d(dtype=wp.int32),
    tether_length: wp.array2d(dtype=float),
):
    """Long-range attachments (Kim et al. 2012): a particle may be no farther from a held
    particle than their geodesic rest distance, which keeps a lifted garment from sagging.
    One anchor per gripper (-1 for none); anchors are held, hence not moved by this pass."""
    for arm in range(2):
        a = tether_anchor[i, arm]
        if a >= 0:
            d = x - particle_q[a]
            dist = wp.length(d)
            limit = tether_length[i, arm]
            if dist > limit:
                x = particle_q[a] + d * (limit / dist)
    return x


@wp.func
def table_contact(
    x: wp.vec3, prev: wp.vec3, table_height: float, static_friction: float, kinetic_friction: float
):
    """Project a particle out of the table plane z = ``table_height`` with Coulomb friction:
    the friction cone acts on the substep's tangential displacement, scaled by the penetration
    depth (Macklin et al. 2014, unified particle physics)."""
    depth = table_height - x[2]
    if depth <= 0.0:
        return x
    moved = x - prev
    tangential = wp.vec3(moved[0], moved[1], 0.0)
    t_len = wp.length(tangential)
    kept = tangential
    if t_len < static_friction * depth:
        kept = wp.vec3(0.0, 0.0, 0.0)
    elif t_len > 0.0:
        kept = tangential * (1.0 - wp.min(kinetic_friction * depth / t_len, 1.0))
    return wp.vec3(prev[0] + kept[0], prev[1] + kept[1], table_height)


@wp.kernel
def project_particles(
    # input
    delta: wp.array(dtype=wp.vec3),
    delta_count: wp.array(dtype=float),
    relaxation: float,
    particle_q_prev: wp.array(dtype=wp.vec3),
    inv_mass: wp.array(dtype=float),
    grasp_gripper: wp.array(dtype=wp.int32),
    table_height: float,
    static_friction: float,
    kinetic_friction: float,
    tether_anchor: wp.array2d(dtype=wp.int32),
    tether_length: wp.array2d(dtype=float),
    # output
    particle_q: wp.array(dtype=wp.vec3),
):
    """End of an iteration, per particle: the relaxed Jacobi mean of its constraint corrections,
    then the table contact, then the tethers; resets the accumulators.

    Shapes: particle arrays ``(P,)``; tether arrays ``(P, 2)``. Held and frozen particles are
    left where they are.
    """
    i = wp.tid()
    n = delta_count[i]
    correction = delta[i]
    delta[i] = wp.vec3(0.0, 0.0, 0.0)
    delta_count[i] = 0.0
    if effective_inv_mass(inv_mass, grasp_gripper, i) == 0.0:
        return
    x = particle_q[i]
    if n > 0.0:
        x = x + correction * (relaxation / n)
    x = table_contact(x, particle_q_prev[i], table_height, static_friction, kinetic_friction)
    particle_q[i] = tether_limit(x, i, particle_q, tether_anchor, tether_length)


@wp.kernel
def update_velocities(
    # input
    particle_q: wp.array(dtype=wp.vec3),
    particle_q_prev: wp.array(dtype=wp.vec3),
    inv_dt: float,
    # output
    particle_v: wp.array(dtype=wp.vec3),
):
    """Velocities from the substep's displacement. Shapes: all ``(P,)``."""
    i = wp.tid()
    particle_v[i] = (particle_q[i] - particle_q_prev[i]) * inv_dt


@wp.kernel
def flag_broken_particles(
    # input
    particle_q: wp.array(dtype=wp.vec3),
    particle_v: wp.array(dtype=wp.vec3),
    particle_env: wp.array(dtype=wp.int32),
    position_bound: float,
    # output
    env_broken: wp.array(dtype=wp.int32),
):
    """Mark environments with a non-finite or far-flung particle.

    Shapes: particle arrays ``(P,)``; ``env_broken`` ``(B,)``.
    """
    i = wp.tid()
    x = particle_q[i]
    v = particle_v[i]
    finite = wp.isfinite(x) and wp.isfinite(v)
    if not finite or wp.length(x) > position_bound:
        wp.atomic_max(env_broken, particle_env[i], 1)


@wp.kernel
def flag_overstretched_constraints(
    # input
    particle_q: wp.array(dtype=wp.vec3),
    constraint_pairs: wp.array(dtype=wp.vec2i),
    rest_length: wp.array(dtype=float),
    particle_env: wp.array(dtype=wp.int32),
    max_strain: float,
    # output
    env_broken: wp.array(dtype=wp.int32),
):
    """Mark environments where a constraint is stretched beyond ``max_strain`` times its rest
    length, the signature of an exploding solve. Shapes: constraints ``(C,)``, ``env_broken`` ``(B,)``.
    """
    c = wp.tid()
    pair = constraint_pairs[c]
    length = wp.length(particle_q[pair[0]] - particle_q[pair[1]])
    if length > max_strain * rest_length[c]:
        wp.atomic_max(env_broken, particle_env[pair[0]], 2)


@wp.kernel
def max_speed_per_env(
    # input
    particle_v: wp.array(dtype=wp.vec3),
    particle_env: wp.array(dtype=wp.int32),
    # output
    env_speed: wp.array(dtype=float),
):
    """Per-environment largest particle speed max_i |v_i| (m/s), into a zeroed output.
    Shapes: ``(P,)`` in, ``(B,)`` out."""
    i = wp.tid()
    wp.atomic_max(env_speed, particle_env[i], wp.length(particle_v[i]))


@wp.kernel
def accumulate_kinetic_energy(
    # input
    particle_v: wp.array(dtype=wp.vec3),
    inv_mass: wp.array(dtype=float),
    particle_env: wp.array(dtype=wp.int32),
    # output
    env_energy: wp.array(dtype=float),
):
    """Per-environment kinetic energy 0.5 m |v|^2. Shapes: ``(P,)`` in, ``(B,)`` out."""
    i = wp.tid()
    w = inv_mass[i]
    if w > 0.0:
        v = particle_v[i]
        wp.atomic_add(env_energy, particle_env[i], 0.5 * wp.dot(v, v) / w)
