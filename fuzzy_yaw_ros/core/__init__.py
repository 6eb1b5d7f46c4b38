# Copyright 2026 fuzzy_yaw_ros maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""The algorithm core (numpy only): features, memberships, rules, models, metrics, model files."""

from .features import box_features, FEATURE_NAMES, MODEL_INPUTS, model_inputs, validate_features
from .kinds import MODEL_KINDS
from .mamdani import MamdaniYaw
from .metrics import compute_metrics, METRIC_KEYS
from .model_file import load_model, model_from_dict, model_to_dict, save_model
from .sugeno import SugenoYaw

__all__ = [
    'FEATURE_NAMES', 'MODEL_INPUTS', 'box_features', 'model_inputs', 'validate_features',
    'MODEL_KINDS',
    'MamdaniYaw', 'SugenoYaw', 'METRIC_KEYS', 'compute_metrics',
    'load_model', 'save_model', 'model_to_dict', 'model_from_dict',
]
