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
The paper's regression baselines (section 6.1) on the same three inputs.

Fixed, seeded hyper-parameters (docs/benchmark.md); scale-dependent models standardize inside
their pipeline. scikit-learn (the `eval` extra) is imported in make_baseline only.
"""

from typing import Any

import numpy as np

# name -> (display label, main structure (paper Table "computational volume"),
#          hyper-parameters in words).
BASELINES = {
    'linear': ('Linear Regression', 'Linear mapping',
               'LinearRegression() (ordinary least squares, raw inputs)'),
    'ridge': ('Ridge Regression', 'Regularized linear mapping',
              'StandardScaler + Ridge(alpha=1.0)'),
    'svr': ('SVR', 'RBF-kernel regression',
            "StandardScaler + SVR(kernel='rbf', C=10.0, epsilon=0.05, gamma='scale', "
            'cache_size=500)'),
    'rf': ('Random Forest', 'Tree ensemble',
           'RandomForestRegressor(n_estimators=100, min_samples_leaf=1, max_features=1.0, '
           'n_jobs=1, random_state=0)'),
    'mlp': ('Shallow MLP', 'One-hidden-layer neural regressor',
            "StandardScaler + MLPRegressor(hidden_layer_sizes=(32,), activation='tanh', "
            "solver='lbfgs', alpha=1e-4, max_iter=1000, random_state=0), "
            'target standardized (TransformedTargetRegressor)'),
}

RANDOM_STATE = 0


def make_baseline(name: str) -> Any:
    """Return a fresh, unfitted scikit-learn estimator for one of BASELINES."""
    from sklearn.compose import TransformedTargetRegressor
    from sklearn.ensemble import RandomForestRegressor
    from sklearn.linear_model import LinearRegression, Ridge
    from sklearn.neural_network import MLPRegressor
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVR

    if name == 'linear':
        return LinearRegression()
    if name == 'ridge':
        return make_pipeline(StandardScaler(), Ridge(alpha=1.0))
    if name == 'svr':
        return make_pipeline(StandardScaler(), SVR(kernel='rbf', C=10.0, epsilon=0.05,
                                                   gamma='scale', cache_size=500))
    if name == 'rf':
        return RandomForestRegressor(n_estimators=100, min_samples_leaf=1, max_features=1.0,
                                     n_jobs=1, random_state=RANDOM_STATE)
    if name == 'mlp':
        # Why lbfgs and a standardized target: docs/benchmark.md, hyper-parameters.
        mlp = MLPRegressor(hidden_layer_sizes=(32,), activation='tanh', solver='lbfgs',
                           alpha=1e-4, max_iter=1000, random_state=RANDOM_STATE)
        return TransformedTargetRegressor(regressor=make_pipeline(StandardScaler(), mlp),
                                          transformer=StandardScaler())
    raise KeyError(f'unknown baseline {name!r} (known: {", ".join(BASELINES)})')


def fitted_state(estimator):
    """
    Every learned array of a fitted estimator, as {dotted name: ndarray}.

    Walks the public trailing-underscore attributes (scikit-learn's mark of
    fitted state), nested estimators (pipelines, forests) and tree node
    tables. Used by the leakage check: two fits with identical train rows
    must give identical states whatever the test rows are.
    """
    out = {}
    _walk(estimator, 'model', out, depth=0)
    return out


def _walk(obj, prefix, out, depth):
    if depth > 6:
        return
    tree = getattr(obj, 'tree_', None)
    if tree is not None and hasattr(tree, 'threshold'):
        for field in ('children_left', 'children_right', 'feature', 'threshold', 'value'):
            out[f'{prefix}.tree_.{field}'] = np.asarray(getattr(tree, field))
    if hasattr(obj, 'steps'):  # Pipeline
        for step_name, step in obj.steps:
            _walk(step, f'{prefix}.{step_name}', out, depth + 1)
    for key, value in sorted(vars(obj).items()):
        if not key.endswith('_') or key.startswith('_') or key == 'tree_':
            continue
        name = f'{prefix}.{key}'
        if isinstance(value, (list, tuple)) and value and hasattr(value[0], 'fit'):
            for i, item in enumerate(value):
                _walk(item, f'{name}[{i}]', out, depth + 1)
        elif isinstance(value, (list, tuple)) and value and isinstance(value[0], np.ndarray):
            for i, item in enumerate(value):
                out[f'{name}[{i}]'] = item
        elif hasattr(value, 'fit'):
            _walk(value, name, out, depth + 1)
        elif isinstance(value, (np.ndarray, int, float, np.generic)) and not isinstance(
                value, bool):
            out[name] = np.asarray(value)
