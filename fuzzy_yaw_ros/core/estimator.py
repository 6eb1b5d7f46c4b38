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

"""
What both fuzzy yaw models share: scikit-learn's estimator contract.

fit(X, y) or a model file sets the learned, trailing-underscore attributes; reading one of an
unfitted model raises NotFittedError, any other missing name is an AttributeError.
`is_fitted` is the explicit check.
"""

from typing import Any

from .conventions import RELATIVE
from .features import MODEL_INPUTS
from ..errors import NotFittedError


class YawModel:
    """
    Base class of SugenoYaw and MamdaniYaw (and models built on them).

    `path` is the model file the model was loaded from (None when fitted in
    memory); `provenance` is where it came from (the file's provenance, or
    empty): save_model writes it unless given another. `label_mode` is the
    convention of the labels it was fitted on, so of its predictions
    (core.conventions: 'relative' = positive right, 'paper' = positive left).
    """

    kind = ''            # the name in model files and on the command line
    label = ''           # for people: report tables and figures
    structure = ''       # how it computes, in a few words (the paper's Table 4 column)
    hyperparameters = ''
    feature_set = 'paper'  # the inputs it takes: 'paper' (c_x, area, aspect_ratio) or 'camera'
    box_columns: tuple[int, ...] = (0, 1, 2)  # the input columns training_box() bounds
    inputs: tuple[str, ...] = MODEL_INPUTS  # the names of its inputs, as model files list them
    file_block = ''      # the model file's block holding this kind's learned state
    path: str | None
    provenance: dict
    # Learned state every kind has (declared only: an unfitted model has none of it).
    train_cx_median_: float   # train median of c_x, for side consistency
    n_train_: int
    cameras_: list            # training data's cameras, when known (model files list them)
    label_mode: str           # the labels' convention, so the predictions' (core.conventions)
    # Share of the training rows outside training_box() (core.training_range); None when
    # loaded from a file written before fit recorded it.
    train_out_of_range_fraction_: float | None
    # The 90 % interval of its predictions (core.uncertainty.ConformalInterval): set by the
    # fit command and model files that carry one; absent otherwise (getattr(..., None)).
    interval_: Any

    def __init__(self):
        self.path = None
        self.provenance = {}
        self.label_mode = RELATIVE

    def block_to_dict(self) -> dict:
        """Return this kind's block of the model file (model_file.model_to_dict)."""
        raise NotImplementedError

    def read_block(self, r: Any, data: Any) -> None:
        """Set this kind's learned state from its block of a model file (r: FieldReader)."""
        raise NotImplementedError

    def regression_rank(self) -> int | None:
        """Return the rank of a least-squares fit, None for a kind without one."""
        return None

    @property
    def is_fitted(self) -> bool:
        """Whether fit() or load_model() has set the learned state (every kind sets n_train_)."""
        return 'n_train_' in self.__dict__

    def check_fitted(self) -> None:
        """Raise NotFittedError unless the model is fitted."""
        if not self.is_fitted:
            raise NotFittedError(self._not_fitted('n_train_'))

    def _not_fitted(self, name: str) -> str:
        return (f'this {type(self).__name__} is not fitted (it has no {name}): '
                f'call fit(X, y) or load it with load_model(path) first')

    def __getattr__(self, name: str):
        # Python calls this only when ordinary lookup fails, so fitted models pay
        # nothing for it on the prediction path.
        if not name.startswith('__') and not self.is_fitted and (
                name.startswith('_') or name in learned_names(type(self))):
            raise NotFittedError(self._not_fitted(name))
        raise AttributeError(f'{type(self).__name__!r} object has no attribute {name!r}')


def learned_names(cls: type) -> frozenset[str]:
    """Return the learned-state attributes a model class declares (annotated, ending in _)."""
    names = _LEARNED.get(cls)
    if names is None:
        names = frozenset(n for c in cls.__mro__ for n in vars(c).get('__annotations__', {})
                          if n.endswith('_') and not n.startswith('_'))
        _LEARNED[cls] = names
    return names


_LEARNED: dict[type, frozenset[str]] = {}
