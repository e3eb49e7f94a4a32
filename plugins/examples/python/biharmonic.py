"""Biharmonic weights from libigl (pip install libigl) for Xface-rs.

For each feature point, over its zone of influence: 1 at the point, 0 at the zone's other
feature points and on the zone's edge, and in between the smoothest weight there is — bounded
biharmonic weights (Jacobson et al. 2011, igl.bbw) or unconstrained biharmonic ones
(igl.harmonic with k = 2). Outside the zone the weight is 0. The weights are computed once, at
bind time; every frame is then the host's own sparse product.

    xface --plugin plugins/examples/python/biharmonic.py compare \
        --deformer raised-cosine --deformer biharmonic --fap joy.fap -o report/
"""

import igl
import numpy as np
import scipy.sparse
from scipy.sparse.csgraph import connected_components


class Deformer:
    name = "biharmonic"
    version = "0.1.0"
    description = "biharmonic weights (libigl): 1 at each feature point, 0 on its zone's edge"
    params = {"bounded": (1.0, "1: bounded to [0, 1] (igl.bbw); 0: unconstrained (igl.harmonic)")}

    def bind(self, region, params):
        rows, columns, values = [], [], []
        by_point = {}
        for column, influence in enumerate(region.influences):
            if influence.falloff == "uniform":  # the config asks the whole zone to follow
                zone = region.points[influence.point].zone
                weights = np.ones(len(zone))
            else:
                if influence.point not in by_point:
                    by_point[influence.point] = zone_weights(region, influence.point, params)
                zone, weights = by_point[influence.point]
            rows.append(zone)
            columns.append(np.full(len(zone), column))
            values.append(weights)
        shape = (len(region.vertices), len(region.influences))
        if not rows:
            return scipy.sparse.coo_matrix(shape)
        return scipy.sparse.coo_matrix(
            (np.concatenate(values), (np.concatenate(rows), np.concatenate(columns))), shape
        )


def zone_weights(region, index, params):
    """The zone of point `index` and its weight at each of the zone's vertices."""
    point = region.points[index]
    zone = point.zone
    local = {v: i for i, v in enumerate(zone)}
    handle = local.get(point.vertex)
    if handle is None:  # a point between vertices: its nearest vertex in the zone
        handle = int(np.argmin(np.linalg.norm(region.vertices[zone] - point.position, axis=1)))
    others = [local[p.vertex] for p in region.points if p.vertex in local and p is not point]
    edge = [local[v] for v in region.edge_of(zone)]
    triangles = region.triangles_of(zone)
    # Vertices on no triangle, and pieces of the zone that touch no constraint, stay at 0.
    free = np.zeros(len(zone), dtype=bool)
    free[triangles.ravel()] = True
    pieces = piece_of(len(zone), triangles)
    fixed = set(others) | set(edge) | set(np.flatnonzero(~free))
    for piece in set(pieces[free]):
        members = np.flatnonzero(pieces == piece)
        if handle not in members and not fixed.intersection(members):
            fixed.update(members)
    fixed.discard(handle)
    b = np.array([handle] + sorted(fixed), dtype=np.int64)
    bc = np.zeros((len(b), 1))
    bc[0, 0] = 1.0
    if len(triangles) == 0:
        weights = np.zeros(len(zone))
    elif params["bounded"] != 0:
        weights = igl.bbw(region.vertices[zone], triangles, b, bc)[:, 0]
    else:
        weights = igl.harmonic(region.vertices[zone], triangles, b, bc, 2)[:, 0]
    weights[b] = bc[:, 0]  # the constraints exactly
    return zone, weights


def piece_of(count, triangles):
    """The connected piece of each of `count` vertices, through the triangles' edges."""
    edges = np.vstack([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    graph = scipy.sparse.coo_matrix(
        (np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(count, count)
    )
    return connected_components(graph, directed=False)[1]
