"""The simulated-annealing loop compiled (numba): GraspIt!'s schedule, neighbours, legality,
guided potential energy and Metropolis acceptance for C chains, a block of steps per call.

``planner.annealing`` drives it; the numpy modules stay the reference it is tested against:
``annealing_space`` (neighbours, states, acceptance), ``annealing_energy`` (the energy with
scipy's qhull) and ``PlannerHand.link_poses`` (kinematics). The kernel computes the same
quantities, in float64 throughout:

- SDF distance and gradient: ``planner.sdf_kernel`` (as ``ObjectSdf``, in float64);
- the 3-D force-space epsilon: an incremental convex hull (``hull_epsilon``) instead of qhull;
  points within a tolerance of the hull built so far are skipped, which changes no facet
  distance by more than that tolerance (tested against qhull); the rare input on which it meets
  a degenerate triangle goes to qhull itself (``force_epsilon``, from compiled code);
- random numbers: numba's own generator, seeded once per run (so a seed is still
  deterministic, but the stream differs from numpy's Generator).

A block records every jump (state, energy, step) in order, so the caller offers them to the best
list exactly as a per-step loop would.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, objmode

from planner.annealing_energy import force_epsilon
from planner.sdf_kernel import distance_at, sample_into
from planner.transform_kernel import compose


@njit(cache=True)
def seed(value: int) -> None:
    """Seed the kernel's random generator (numba's, one per process)."""
    np.random.seed(value)  # noqa: NPY002 (numba's generator: no Generator API in nopython)


@njit(cache=True)
def _state_to_grasp(s, center, origin_spread, origin_fingers, distal, q_lo, q_hi, X, q):
    """X_OH (4 x 4) and the clamped joints q (7) of one state (``annealing_space``)."""
    theta, phi, alpha = s[3], s[4], s[5]
    ax = math.sin(theta) * math.cos(phi)
    ay = math.sin(theta) * math.sin(phi)
    az = math.cos(theta)
    sa, ca = math.sin(alpha), math.cos(alpha)
    v = 1.0 - ca
    X[0, 0] = ca + ax * ax * v
    X[0, 1] = ax * ay * v - az * sa
    X[0, 2] = ax * az * v + ay * sa
    X[1, 0] = ay * ax * v + az * sa
    X[1, 1] = ca + ay * ay * v
    X[1, 2] = ay * az * v - ax * sa
    X[2, 0] = az * ax * v - ay * sa
    X[2, 1] = az * ay * v + ax * sa
    X[2, 2] = ca + az * az * v
    for a in range(3):
        X[a, 3] = center[a] + s[a]
        X[3, a] = 0.0
    X[3, 3] = 1.0
    prox = origin_fingers + s[7] / math.sqrt(3.0)
    q[0] = min(max(origin_spread + s[6], q_lo[0]), q_hi[0])
    for f in range(3):
        q[1 + f] = min(max(prox, q_lo[1 + f]), q_hi[1 + f])
    for f in range(3):
        q[4 + f] = min(max(q[1 + f] * distal[f], q_lo[4 + f]), q_hi[4 + f])


@njit(cache=True)
def _link_poses(X_OH, q, q_lo, q_hi, coupling, offset, K, K2, X_PJ, X_JC, X_HB, root, parent,
                child, out):
    """Link poses (L x 4 x 4, in O) of one hand (``PlannerHand.link_poses``)."""
    qc = np.empty(len(q))
    for i in range(len(q)):
        qc[i] = min(max(q[i], q_lo[i]), q_hi[i])
    compose(X_OH, X_HB, out[root])
    Xq = np.eye(4)
    A = np.empty((4, 4))
    B = np.empty((4, 4))
    for j in range(len(parent)):
        value = offset[j]
        for i in range(len(qc)):
            value += coupling[j, i] * qc[i]
        s, c = math.sin(value), math.cos(value)
        for a in range(3):
            for b in range(3):
                Xq[a, b] = (1.0 if a == b else 0.0) + s * K[j, a, b] + (1.0 - c) * K2[j, a, b]
        compose(X_PJ[j], Xq, A)
        compose(A, X_JC[j], B)
        compose(out[parent[j]], B, out[child[j]])


@njit(cache=True)
def _legal(poses, samp_link, samp_local, grid, origin, spacing, margin, plane, use_plane):
    """No hand sample deeper than ``margin`` in the object (or below the plane); stops at the
    first one that is."""
    dist = grid[0]
    for n in range(len(samp_link)):
        X = poses[samp_link[n]]
        sx, sy, sz = samp_local[n, 0], samp_local[n, 1], samp_local[n, 2]
        x = X[0, 0] * sx + X[0, 1] * sy + X[0, 2] * sz + X[0, 3]
        y = X[1, 0] * sx + X[1, 1] * sy + X[1, 2] * sz + X[1, 3]
        z = X[2, 0] * sx + X[2, 1] * sy + X[2, 2] * sz + X[2, 3]
        if use_plane and x * plane[0] + y * plane[1] + z * plane[2] + plane[3] < -margin:
            return False
        if distance_at(dist, origin, spacing, x, y, z) < -margin:
            return False
    return True


@njit(cache=True)
def _unit3(v, out):
    length = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if length > 1e-12:
        for a in range(3):
            out[a] = v[a] / length
    else:
        out[0], out[1], out[2] = 0.0, 0.0, 1.0


@njit(cache=True)
def _tangent_basis(n, ref, t1, t2):
    """``quality.tangent_basis`` for one unit normal and a reference direction."""
    dot = ref[0] * n[0] + ref[1] * n[1] + ref[2] * n[2]
    for a in range(3):
        t1[a] = ref[a] - dot * n[a]
    length = math.sqrt(t1[0] ** 2 + t1[1] ** 2 + t1[2] ** 2)
    if length < 1e-6:
        m = 0
        for a in range(1, 3):
            if abs(n[a]) < abs(n[m]):
                m = a
        e = np.zeros(3)
        e[m] = 1.0
        t1[0] = n[1] * e[2] - n[2] * e[1]
        t1[1] = n[2] * e[0] - n[0] * e[2]
        t1[2] = n[0] * e[1] - n[1] * e[0]
        length = math.sqrt(t1[0] ** 2 + t1[1] ** 2 + t1[2] ** 2)
    for a in range(3):
        t1[a] /= length
    t2[0] = n[1] * t1[2] - n[2] * t1[1]
    t2[1] = n[2] * t1[0] - n[0] * t1[2]
    t2[2] = n[0] * t1[1] - n[1] * t1[0]


@njit(cache=True)
def _plane(P, a, b, c, out):
    """Unit normal and offset (n . x = off) of the triangle a, b, c (counter-clockwise seen from
    outside); False when degenerate."""
    u = P[b] - P[a]
    v = P[c] - P[a]
    nx = u[1] * v[2] - u[2] * v[1]
    ny = u[2] * v[0] - u[0] * v[2]
    nz = u[0] * v[1] - u[1] * v[0]
    length = math.sqrt(nx * nx + ny * ny + nz * nz)
    if length <= 1e-300:
        return False
    out[0], out[1], out[2] = nx / length, ny / length, nz / length
    out[3] = out[0] * P[a, 0] + out[1] * P[a, 1] + out[2] * P[a, 2]
    return True


@njit(cache=True)
def hull_epsilon(P, interior_tol):
    """Distance from the origin to the nearest facet of the 3-D convex hull of P (M x 3) when
    the origin is more than ``interior_tol`` inside it, else 0 (``annealing_energy.force_epsilon``
    without qhull); -1 when the hull could not be built (a degenerate fan triangle), which the
    caller treats as qhull's failure (epsilon 0).

    Incremental hull: a starting tetrahedron from extreme points, then every point more than
    tol = 1e-10 x (largest coordinate) outside the current hull replaces the triangles it sees
    by the fan to their horizon. Every point then lies at most tol beyond every facet plane and
    every facet's vertices are points, so each facet's offset is its support value to within tol
    and epsilon is the smallest offset. Fewer than 4 points, or all within tol of a line or
    plane (rank < 3): 0."""
    M = len(P)
    if M < 4:
        return 0.0
    scale = 0.0
    for i in range(M):
        for a in range(3):
            scale = max(scale, abs(P[i, a]))
    if scale == 0.0:
        return 0.0
    tol = 1e-10 * scale
    i0, i1 = 0, 0
    best = -1.0
    for a in range(3):  # the widest pair along an axis
        lo_i, hi_i = 0, 0
        for i in range(M):
            if P[i, a] < P[lo_i, a]:
                lo_i = i
            if P[i, a] > P[hi_i, a]:
                hi_i = i
        if P[hi_i, a] - P[lo_i, a] > best:
            best, i0, i1 = P[hi_i, a] - P[lo_i, a], lo_i, hi_i
    if best <= tol:
        return 0.0
    axis = (P[i1] - P[i0]) / math.sqrt(np.sum((P[i1] - P[i0]) ** 2))
    i2, best = -1, tol
    for i in range(M):  # the farthest from their line
        r = P[i] - P[i0]
        along = np.sum(r * axis)
        off = math.sqrt(max(np.sum(r * r) - along * along, 0.0))
        if off > best:
            best, i2 = off, i
    if i2 < 0:
        return 0.0
    pl = np.empty(4)
    if not _plane(P, i0, i1, i2, pl):
        return 0.0
    i3, best = -1, tol
    for i in range(M):  # the farthest from their plane
        h = abs(np.sum(P[i] * pl[:3]) - pl[3])
        if h > best:
            best, i3 = h, i
    if i3 < 0:
        return 0.0
    cap = 4 * M + 16
    faces = np.empty((cap, 3), dtype=np.int64)
    planes = np.empty((cap, 4))
    visible = np.zeros(cap, dtype=np.bool_)
    edges = np.empty((3 * cap, 2), dtype=np.int64)
    nf = 0
    centroid = (P[i0] + P[i1] + P[i2] + P[i3]) / 4.0
    tet = ((i0, i1, i2), (i0, i1, i3), (i0, i2, i3), (i1, i2, i3))
    for t in range(4):
        a, b, c = tet[t]
        _plane(P, a, b, c, pl)
        if np.sum(centroid * pl[:3]) - pl[3] > 0.0:  # the centroid must lie behind: flip
            b, c = c, b
            _plane(P, a, b, c, pl)
        faces[nf, 0], faces[nf, 1], faces[nf, 2] = a, b, c
        planes[nf] = pl
        nf += 1
    for i in range(M):
        if i == i0 or i == i1 or i == i2 or i == i3:
            continue
        ne = 0
        for f in range(nf):
            visible[f] = (P[i, 0] * planes[f, 0] + P[i, 1] * planes[f, 1]
                          + P[i, 2] * planes[f, 2] - planes[f, 3]) > tol
            if visible[f]:
                for e in range(3):
                    edges[ne, 0] = faces[f, e]
                    edges[ne, 1] = faces[f, (e + 1) % 3]
                    ne += 1
        if ne == 0:
            continue
        kept = 0
        for f in range(nf):  # drop the visible faces, keeping the order of the rest
            if not visible[f]:
                faces[kept] = faces[f]
                planes[kept] = planes[f]
                kept += 1
        nf = kept
        for e in range(ne):  # a visible edge whose reverse is not visible is on the horizon
            a, b = edges[e, 0], edges[e, 1]
            horizon = True
            for g in range(ne):
                if edges[g, 0] == b and edges[g, 1] == a:
                    horizon = False
                    break
            if horizon:
                if nf >= cap or not _plane(P, a, b, i, pl):
                    return -1.0
                faces[nf, 0], faces[nf, 1], faces[nf, 2] = a, b, i
                planes[nf] = pl
                nf += 1
    eps = np.inf
    for f in range(nf):
        eps = min(eps, planes[f, 3])
    return eps if eps > interior_tol else 0.0


@njit(cache=True)
def _energy(poses, c_link, c_point, c_normal, grid, origin, spacing, max_distance,
            min_alignment, count_factor, min_count, normal_weight, cos_e, sin_e, directions,
            interior_tol, forces):
    """Guided potential energy of one posed hand (``GuidedPotentialEnergy``): (energy, epsilon,
    hull: 0 when screened out before any hull, 1 when the kernel's hull decided, -1 when qhull
    did because the kernel's hull met a degenerate case)."""
    V, E = len(c_link), len(cos_e)
    buf = np.empty(4)
    p = np.empty(3)
    nrm = np.empty(3)
    lx = np.empty(3)
    g = np.empty(3)
    d_all = np.empty(V)
    grad_all = np.empty((V, 3))
    sf_all = np.empty(V)
    contact = 0.0
    count = 0
    for v in range(V):
        X = poses[c_link[v]]
        for a in range(3):
            p[a] = (X[a, 0] * c_point[v, 0] + X[a, 1] * c_point[v, 1] + X[a, 2] * c_point[v, 2]
                    + X[a, 3])
            nrm[a] = (X[a, 0] * c_normal[v, 0] + X[a, 1] * c_normal[v, 1]
                      + X[a, 2] * c_normal[v, 2])
        sample_into(grid, origin, spacing, p, buf)
        d = buf[0]
        _unit3(buf[1:], g)
        sign = -1.0 if d > 0 else (1.0 if d < 0 else -1.0)
        alignment = sign * (nrm[0] * g[0] + nrm[1] * g[1] + nrm[2] * g[2])
        d_mm = d * 1e3
        contact += abs(d_mm) + normal_weight * (1.0 - alignment)
        dp = max(d_mm, 0.0)
        sf = 0.0
        if alignment >= min_alignment and dp <= max_distance:
            sf = math.cos(math.pi * dp / max_distance) + 1.0
        if sf > count_factor:
            count += 1
        d_all[v] = d
        grad_all[v] = g
        sf_all[v] = sf
    contact /= V
    if count < min_count:
        return contact, 0.0, 0
    m = 0
    inward = np.empty(3)
    t1 = np.empty(3)
    t2 = np.empty(3)
    for v in range(V):
        if sf_all[v] <= 0.0:
            continue  # zero-scaled contacts add only the origin
        X = poses[c_link[v]]
        for a in range(3):
            p[a] = (X[a, 0] * c_point[v, 0] + X[a, 1] * c_point[v, 1] + X[a, 2] * c_point[v, 2]
                    + X[a, 3]) - d_all[v] * grad_all[v, a]
            lx[a] = X[a, 0]
        sample_into(grid, origin, spacing, p, buf)
        _unit3(buf[1:], g)
        for a in range(3):
            inward[a] = -g[a]
        _tangent_basis(inward, lx, t1, t2)
        for e in range(E):
            for a in range(3):
                forces[m, a] = sf_all[v] * (inward[a] + cos_e[e] * t1[a] + sin_e[e] * t2[a])
            m += 1
    for u in range(len(directions)):
        h = -np.inf
        for i in range(m):
            h = max(h, forces[i, 0] * directions[u, 0] + forces[i, 1] * directions[u, 1]
                    + forces[i, 2] * directions[u, 2])
        if not h > interior_tol:
            return contact, 0.0, 0
    eps = hull_epsilon(forces[:m], interior_tol)
    built = 1
    if eps < 0.0:  # the incremental hull met a degenerate fan: qhull decides
        built = -1
        P = forces[:m].copy()
        with objmode(eps="float64"):
            eps = force_epsilon(P, interior_tol)
    if eps > 0.0:
        return -eps, eps, built
    return contact, 0.0, built


@njit(cache=True)
def score_states(states, center, space_f, distal, q_lo, q_hi, coupling, offset, K, K2, X_PJ,
                 X_JC, X_HB, root, parent, child, samp_link, samp_local, grid, origin, spacing,
                 margin, plane, use_plane, c_link, c_point, c_normal, energy_f, cos_e, sin_e,
                 directions):
    """Legality and energy of N states (energy +inf where illegal): (legal, energy, epsilon)."""
    N = len(states)
    L = len(parent) + 1
    legal = np.zeros(N, dtype=np.bool_)
    energy = np.full(N, np.inf)
    eps = np.zeros(N)
    X = np.eye(4)
    q = np.empty(7)
    poses = np.empty((L, 4, 4))
    forces = np.empty((len(c_link) * len(cos_e), 3))
    for n in range(N):
        _state_to_grasp(states[n], center, space_f[0], space_f[1], distal, q_lo, q_hi, X, q)
        _link_poses(X, q, q_lo, q_hi, coupling, offset, K, K2, X_PJ, X_JC, X_HB, root, parent,
                    child, poses)
        if not _legal(poses, samp_link, samp_local, grid, origin, spacing, margin, plane,
                      use_plane):
            continue
        legal[n] = True
        energy[n], eps[n], _ = _energy(poses, c_link, c_point, c_normal, grid, origin, spacing,
                                       energy_f[0], energy_f[1], energy_f[2], int(energy_f[3]),
                                       energy_f[4], cos_e, sin_e, directions, energy_f[5],
                                       forces)
    return legal, energy, eps


@njit(cache=True)
def _ingber(u, T):
    y = T * ((1.0 + 1.0 / T) ** abs(2.0 * u - 1.0) - 1.0)
    return -y if u < 0.5 else y


@njit(cache=True)
def _neighbour(base, T, lo, hi, jump, circ, max_redraws, out):
    """One Ingber neighbour of ``base`` (``annealing_space.neighbours``)."""
    for a in range(len(base)):
        v = base[a]
        span = hi[a] - lo[a]
        for _ in range(max(max_redraws, 1)):
            v = base[a] + _ingber(np.random.random(), T) * jump[a]  # noqa: NPY002
            if circ[a]:
                if v > hi[a]:
                    v -= span
                elif v < lo[a]:
                    v += span
            if lo[a] <= v <= hi[a]:
                break
        out[a] = min(max(v, lo[a]), hi[a])


@njit(cache=True)
def anneal_block(states, energies, k_begin, k_end, schedule, lo, hi, jump, circ, max_redraws,
                 max_attempts, center, space_f, distal, q_lo, q_hi, coupling, offset, K, K2,
                 X_PJ, X_JC, X_HB, root, parent, child, samp_link, samp_local, grid, origin,
                 spacing, margin, plane, use_plane, c_link, c_point, c_normal, energy_f, cos_e,
                 sin_e, directions, jump_states, jump_energies, jump_steps):
    """Steps k_begin .. k_end - 1 of C chains in lockstep (``planner.annealing``), updating
    ``states`` / ``energies`` in place and writing every jump, in order, to the jump arrays
    (capacity (k_end - k_begin) x C). Returns (jumps, fails, hulls by the kernel, hulls that
    went to qhull)."""
    t0, c, d, nbr_adj, err_adj = schedule[0], schedule[1], schedule[2], schedule[3], schedule[4]
    C = len(states)
    L = len(parent) + 1
    X = np.eye(4)
    q = np.empty(7)
    poses = np.empty((L, 4, 4))
    cand = np.empty(8)
    forces = np.empty((len(c_link) * len(cos_e), 3))
    jumps = fails = hulls = overruns = 0
    for k in range(k_begin, k_end):
        T = t0 * math.exp(-c * float(k) ** (1.0 / d))
        for ch in range(C):
            legal = False
            for _ in range(1 + max_attempts):
                _neighbour(states[ch], T * nbr_adj, lo, hi, jump, circ, max_redraws, cand)
                _state_to_grasp(cand, center, space_f[0], space_f[1], distal, q_lo, q_hi, X, q)
                _link_poses(X, q, q_lo, q_hi, coupling, offset, K, K2, X_PJ, X_JC, X_HB, root,
                            parent, child, poses)
                if _legal(poses, samp_link, samp_local, grid, origin, spacing, margin, plane,
                          use_plane):
                    legal = True
                    break
            e_new = np.inf
            if legal:
                e_new, _, built = _energy(poses, c_link, c_point, c_normal, grid, origin,
                                          spacing, energy_f[0], energy_f[1], energy_f[2],
                                          int(energy_f[3]), energy_f[4], cos_e, sin_e,
                                          directions, energy_f[5], forces)
                if built == 1:
                    hulls += 1
                elif built == -1:
                    overruns += 1
            else:
                fails += 1
            delta = (energies[ch] - e_new) * err_adj
            P = 1.0 if delta > 0 else math.exp(min(delta, 0.0) / T)
            u = np.random.random()  # noqa: NPY002
            if legal and P > u:
                states[ch] = cand
                energies[ch] = e_new
                jump_states[jumps] = cand
                jump_energies[jumps] = e_new
                jump_steps[jumps] = k
                jumps += 1
    return jumps, fails, hulls, overruns
