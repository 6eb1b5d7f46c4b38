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

The constructor stores no learned state; fit(X, y) (or a model file) sets it,
in trailing-underscore attributes, and returns the model. Asking an unfitted
model for anything learned raises NotFittedError, which says what to do,
instead of an AttributeError naming a private cache.
"""

from .conventions import RELATIVE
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

    def __init__(self):
        self.path = None
        self.provenance = {}
        self.label_mode = RELATIVE

    def __getattr__(self, name):
        # Python calls this only when ordinary lookup fails, so fitted models pay
        # nothing for it on the prediction path.
        if name.startswith('__'):
            raise AttributeError(name)
        raise NotFittedError(f'this {type(self).__name__} is not fitted (it has no {name}): '
                             f'call fit(X, y) or load it with load_model(path) first')
