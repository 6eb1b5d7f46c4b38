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

"""The model kinds' registry for fit, model files and benchmark (docs/architecture.md)."""

from .camera_sugeno import CameraSugenoYaw
from .estimator import YawModel
from .mamdani import MamdaniYaw
from .sugeno import SugenoYaw

MODEL_CLASSES: tuple[type[YawModel], ...] = (SugenoYaw, MamdaniYaw, CameraSugenoYaw)
# --model NAME: the kinds, each on the paper features (CameraSugenoYaw is 'sugeno' on 'camera').
MODEL_KINDS = {cls.kind: cls for cls in MODEL_CLASSES if cls.feature_set == 'paper'}
FEATURE_SETS = tuple(dict.fromkeys(cls.feature_set for cls in MODEL_CLASSES))
_BY_KIND_AND_FEATURES = {(cls.kind, cls.feature_set): cls for cls in MODEL_CLASSES}


def model_class(kind: str, feature_set: str = 'paper') -> type[YawModel] | None:
    """Return the class of `kind` on `feature_set`, None when there is no such pair."""
    return _BY_KIND_AND_FEATURES.get((kind, feature_set))


def kinds_of(feature_set: str) -> list[str]:
    """Return the kinds that take `feature_set`, in registry order."""
    return [cls.kind for cls in MODEL_CLASSES if cls.feature_set == feature_set]
