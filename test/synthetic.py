"""Small synthetic data for tests: boxes of a target seen by a pinhole camera."""

import numpy as np


def synthetic_boxes(n, seed=0, width=640, height=480):
    """(boxes (n,4), yaw_deg (n,)): a cuboid-ish target at random bearings and ranges."""
    rng = np.random.default_rng(seed)
    f = 500.0
    bearing = rng.uniform(-28, 28, n)                  # deg, positive = right
    rng_m = rng.uniform(1.0, 6.0, n)
    u = width / 2 + f * np.tan(np.radians(bearing))
    w = f * rng.uniform(0.35, 0.5, n) / rng_m
    h = f * rng.uniform(0.2, 0.3, n) / rng_m
    v = height / 2 + f * 1.2 / rng_m * 0.3
    x1 = np.clip(u - w / 2, 0, width - 2)
    x2 = np.clip(u + w / 2, x1 + 1, width)
    y1 = np.clip(v - h / 2, 0, height - 2)
    y2 = np.clip(v + h / 2, y1 + 1, height)
    yaw = bearing + rng.normal(0, 0.1, n)
    return np.c_[x1, y1, x2, y2], yaw


def write_csv(path, n=600, seed=0, width=640, height=480):
    boxes, yaw = synthetic_boxes(n, seed, width, height)
    with open(path, 'w') as f:
        f.write('stamp,x1,y1,x2,y2,image_width,image_height,yaw_deg\n')
        for i, (b, t) in enumerate(zip(boxes, yaw)):
            f.write(f'{i / 30:.6f},{float(b[0])!r},{float(b[1])!r},{float(b[2])!r},{float(b[3])!r},'
                    f'{width},{height},{float(t)!r}\n')
    return path
