"""fuzzy_yaw_ros: interpretable fuzzy yaw correction from bounding-box geometry."""

__version__ = '0.1.0'
