"""The algorithm core: features, membership functions, rules, both fuzzy models,
metrics and model files. numpy only: no rclpy, no rosbags, no file formats
beyond JSON."""

from .features import (FEATURE_NAMES, MODEL_INPUTS, box_features, model_inputs,
                       validate_features)
from .kinds import MODEL_KINDS
from .mamdani import MamdaniYaw
from .metrics import METRIC_KEYS, compute_metrics
from .model_file import load_model, model_from_dict, model_to_dict, save_model
from .sugeno import SugenoYaw

__all__ = [
    'FEATURE_NAMES', 'MODEL_INPUTS', 'box_features', 'model_inputs', 'validate_features',
    'MODEL_KINDS',
    'MamdaniYaw', 'SugenoYaw', 'METRIC_KEYS', 'compute_metrics',
    'load_model', 'save_model', 'model_to_dict', 'model_from_dict',
]
