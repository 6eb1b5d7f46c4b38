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

"""Model files: complete, validated with errors naming the field, atomic, exact."""

import json

from fuzzy_yaw_ros.core import load_model, MamdaniYaw, save_model, SugenoYaw
from fuzzy_yaw_ros.core.camera_sugeno import CameraSugenoYaw
from fuzzy_yaw_ros.errors import ModelFileError, NotFittedError
import numpy as np
import pytest
from synthetic import synthetic_inputs


@pytest.fixture(scope='module')
def data():
    return synthetic_inputs(800, seed=4)


@pytest.fixture(params=['sugeno', 'mamdani'])
def model_path(request, data, tmp_path):
    X, y = data
    model = (SugenoYaw if request.param == 'sugeno' else MamdaniYaw)().fit(X, y)
    path = tmp_path / f'{request.param}.json'
    save_model(model, path, {'source': 'synthetic', 'seed': 4})
    return model, path


def test_round_trip_predicts_bit_identically(model_path, data):
    model, path = model_path
    loaded = load_model(path)
    assert loaded.kind == model.kind
    X = data[0]
    assert np.array_equal(loaded.predict(X), model.predict(X))
    assert [loaded.predict_one(*map(float, x)) for x in X[:50]] == \
        [model.predict_one(*map(float, x)) for x in X[:50]]
    assert loaded.provenance['source'] == 'synthetic'
    assert loaded.provenance['package_version']
    # Saving the loaded model again gives the same bytes.
    again = path.with_name('again.json')
    save_model(loaded, again)
    assert again.read_bytes() == path.read_bytes()


def test_file_is_complete_and_readable(model_path):
    model, path = model_path
    d = json.loads(path.read_text())
    assert d['format'] == 'fuzzy_yaw_ros/model' and d['version'] == 1
    assert d['label_convention']['units'] == 'deg'
    rules = d[model.kind]['rules']
    assert len(rules) == 27
    assert rules[8]['antecedent'] == {'c_x': 'Left', 'area': 'Near', 'aspect_ratio': 'Tall'}
    if model.kind == 'mamdani':
        assert rules[8]['consequent'] == 'SharpLeft'
        assert d['mamdani']['grid']['points'] == 1201
    else:
        assert set(rules[0]) >= {'p', 'q', 's', 't'}
        assert d['sugeno']['rank'] == model.rank_


def _mutate(path, fn):
    d = json.loads(path.read_text())
    fn(d)
    path.write_text(json.dumps(d))


@pytest.mark.parametrize('kind,mutation,field', [
    ('sugeno', lambda d: d.pop('version'), "'version': missing"),
    ('sugeno', lambda d: d.update(version=2), "'version': unsupported version 2"),
    ('sugeno', lambda d: d.update(format='other'), "'format'"),
    ('sugeno', lambda d: d.update(kind='tsk'), "'kind'"),
    ('sugeno', lambda d: d['sugeno']['breakpoints']['area'].update(q50='x'),
     "'sugeno.breakpoints.area.q50': expected a finite number"),
    ('sugeno', lambda d: d['sugeno']['breakpoints']['c_x'].update(q05=2.0),
     "'sugeno.breakpoints.c_x': expected q05 <= q50 <= q95"),
    ('sugeno', lambda d: d['sugeno']['rules'].pop(), "'sugeno.rules': expected 27 rules"),
    ('sugeno', lambda d: d['sugeno']['rules'][3].pop('t'), r"'sugeno.rules\[3\].t': missing"),
    ('sugeno', lambda d: d['sugeno']['rules'][5]['antecedent'].update(c_x='Right'),
     r"'sugeno.rules\[5\].antecedent'"),
    ('sugeno', lambda d: d.pop('provenance'), "'provenance': missing"),
    ('sugeno', lambda d: d.update(train_cx_median=True), "'train_cx_median'"),
    ('mamdani', lambda d: d['mamdani']['rules'][2].update(consequent='Left'),
     r"'mamdani.rules\[2\].consequent': expected 'SharpLeft'"),
    ('mamdani', lambda d: d['mamdani'].update(theta_max=d['mamdani']['theta_min']),
     "'mamdani.theta_max'"),
    ('mamdani', lambda d: d['mamdani']['output_sets']['Zero'].__setitem__(1, 99.0),
     "'mamdani.output_sets.Zero'"),
    ('mamdani', lambda d: d['mamdani']['grid'].update(points=1000), "'mamdani.grid.points'"),
    ('mamdani', lambda d: d['mamdani'].pop('normalization'), "'mamdani.normalization'"),
])
def test_invalid_files_name_the_field(data, tmp_path, kind, mutation, field):
    X, y = data
    path = tmp_path / 'm.json'
    save_model((SugenoYaw if kind == 'sugeno' else MamdaniYaw)().fit(X, y), path)
    _mutate(path, mutation)
    with pytest.raises(ModelFileError, match=field) as info:
        load_model(path)
    assert str(path) in str(info.value)
    assert '\n' not in str(info.value)


@pytest.mark.parametrize('text,needle', [
    ('', 'not valid JSON'),
    ('{"format": "fuzzy_yaw_ros/model", "vers', 'not valid JSON'),
    ('[1, 2]', 'expected an object'),
    ('{"format": "fuzzy_yaw_ros/model", "version": 1, "x": NaN}', 'not valid JSON'),
])
def test_garbage_files(tmp_path, text, needle):
    path = tmp_path / 'bad.json'
    path.write_text(text)
    with pytest.raises(ModelFileError, match=needle):
        load_model(path)


def test_missing_file(tmp_path):
    with pytest.raises(ModelFileError, match='cannot read model file'):
        load_model(tmp_path / 'nope.json')


def test_failed_save_leaves_the_old_file(data, tmp_path, monkeypatch):
    X, y = data
    path = tmp_path / 'm.json'
    save_model(SugenoYaw().fit(X, y), path)
    before = path.read_bytes()
    import fuzzy_yaw_ros.atomic as atomic

    def boom(fd):   # the new text is (partly) in the temporary file by now
        raise OSError(28, 'No space left on device')
    monkeypatch.setattr(atomic.os, 'fsync', boom)
    with pytest.raises(OSError):
        save_model(MamdaniYaw().fit(X, y), path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ['m.json']


@pytest.mark.parametrize('cls', [SugenoYaw, MamdaniYaw])
def test_an_unfitted_model_says_so(cls, tmp_path):
    model = cls()
    assert model.path is None and model.provenance == {}
    assert not hasattr(model, 'coef_') and getattr(model, 'norm_', 'absent') == 'absent'
    for use in (lambda: model.predict([[0.5, 0.01, 1.0]]),
                lambda: model.predict_one(0.5, 0.01, 1.0),
                model.training_box, model.membership_text,
                lambda: save_model(model, tmp_path / 'unfitted.json')):
        with pytest.raises(NotFittedError, match=f'this {cls.__name__} is not fitted .*fit'):
            use()
    assert not (tmp_path / 'unfitted.json').exists()


@pytest.mark.parametrize('cls', [SugenoYaw, MamdaniYaw, CameraSugenoYaw])
def test_a_typo_is_an_attribute_error_not_not_fitted(cls, data):
    model = cls()
    assert not model.is_fitted
    with pytest.raises(NotFittedError):
        model.check_fitted()
    with pytest.raises(NotFittedError, match='not fitted'):
        model.train_cx_median_
    for typo in ('predcit', 'coeff_', 'n_trian_'):
        with pytest.raises(AttributeError, match=f"object has no attribute '{typo}'") as info:
            getattr(model, typo)
        assert not isinstance(info.value, NotFittedError)
    X, y = data
    if cls is CameraSugenoYaw:  # (bearing, elevation, area, aspect_ratio, at_border,
        zero = np.zeros(len(X))  # target_bearing) rows
        X = np.column_stack([X[:, 0], zero, X[:, 1], X[:, 2], zero, X[:, 0]])
    model.fit(X, y)
    assert model.is_fitted
    model.check_fitted()
    for name in ('predcit', 'coeff_', '_no_cache', 'train_cx_median'):
        with pytest.raises(AttributeError) as info:
            getattr(model, name)
        assert not isinstance(info.value, NotFittedError)


def test_a_loaded_model_knows_its_file_and_provenance(model_path):
    model, path = model_path
    assert model.path is None and model.provenance == {}   # fitted in memory
    loaded = load_model(path)
    assert loaded.path == str(path) and loaded.provenance['seed'] == 4
