"""The Gaussian example (plugins/examples/gaussian) in Python, in float32 as the Rust one: the
tests compare the two, vertex for vertex."""

import numpy as np
import scipy.sparse

AXES = {"along_x": [0], "along_y": [1], "along_z": [2], "spherical": [0, 1, 2]}


class Deformer:
    name = "gaussian-py"
    description = "the Gaussian example in Python"
    params = {"sigma": (0.4, "width of the bell as a fraction of the zone's radius")}

    def bind(self, region, params):
        if not params["sigma"] > 0:
            raise ValueError(f"sigma must be above 0, found {params['sigma']}")
        vertices = region.vertices.astype(np.float32)
        weights = scipy.sparse.lil_matrix((len(vertices), len(region.influences)), dtype=np.float32)
        for column, influence in enumerate(region.influences):
            point = region.points[influence.point]
            axes = AXES.get(influence.falloff, [])
            offset = vertices[point.zone][:, axes] - point.position.astype(np.float32)[axes]
            d = np.sqrt((offset * offset).sum(axis=1, dtype=np.float32))
            d_max = d.max(initial=np.float32(0))
            if d_max == 0:
                weights[point.zone, column] = 1.0
                continue
            sigma = np.float32(params["sigma"]) * d_max
            taper = (np.float32(1) - (d / d_max) ** 2) ** 2
            bell = np.exp(-d * d / (np.float32(2) * sigma * sigma))
            weights[point.zone, column] = (bell * taper)[:, None]
        return weights
