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
Fuzzed model files: mutated documents, damaged bytes, numbers of any size.

A file loads into a model that predicts finite yaws, or fails with a
ModelFileError naming the file and the field.
"""

import copy
import json
import math

from fuzzing import byte_mutation, FIXTURES_OK, MODELS, note, Quiet
from fuzzy_yaw_ros.core import load_model, save_model
from fuzzy_yaw_ros.core.mamdani import output_grid, output_sets
from fuzzy_yaw_ros.errors import ModelFileError
import numpy as np
from optional import need
import pytest

hypothesis = need('hypothesis')
given, settings, st = hypothesis.given, hypothesis.settings, hypothesis.strategies


def _saved(model, scratch):
    path = scratch / f'{model.kind}.json'
    save_model(model, path, {'source': 'synthetic', 'seed': 6})
    return path.read_bytes()


# Typical inputs: c_x in [0, 1], area in [1e-4, 0.5], aspect ratio in [0.2, 5].
_TYPICAL = np.array(np.meshgrid(np.linspace(0, 1, 6), np.geomspace(1e-4, 0.5, 5),
                                np.geomspace(0.2, 5, 5))).reshape(3, -1).T


def _load_outcome(path):
    """Return the loaded model, or None after a one-line ModelFileError naming the file."""
    try:
        model = load_model(path)
    except ModelFileError as err:
        assert str(path) in str(err) and '\n' not in str(err)
        note('ModelFileError')
        return None
    note('model loaded')
    yaw = model.predict(_TYPICAL)
    assert np.isfinite(yaw).all()
    assert all(math.isfinite(model.predict_one(*map(float, x))) for x in _TYPICAL[::7])
    return model


def _paths(node, at=()):
    """Every (path, value) of a JSON document, the root excluded."""
    items = node.items() if isinstance(node, dict) else \
        enumerate(node) if isinstance(node, list) else ()
    for key, value in items:
        yield at + (key,), value
        yield from _paths(value, at + (key,))


def _node(doc, path):
    for key in path:
        doc = doc[key]
    return doc


def _parent(doc, path):
    return _node(doc, path[:-1])


_HUGE = st.sampled_from([1e308, -1e308, 1.7976931348623157e308, 1e300, -1e200, 5e-324,
                         10**30, -(10**30), 2**63, 10**400])
_JSON_VALUE = st.one_of(
    st.none(), st.booleans(), st.integers(), st.floats(allow_nan=False, allow_infinity=False),
    _HUGE, st.sampled_from([math.nan, math.inf, -math.inf, -1, -1.0, 0, 0.0, '', [], {}]),
    st.text(max_size=8), st.lists(st.integers(), max_size=4),
    st.dictionaries(st.text(max_size=4), st.integers(), max_size=3))


@st.composite
def _document_mutation(draw, doc):
    """Return (a changed copy of doc, what was done) for the structural mutations."""
    doc = copy.deepcopy(doc)
    paths = list(_paths(doc))
    op = draw(st.sampled_from(['delete', 'extra', 'replace', 'replace', 'resize', 'header']))
    if op == 'header':
        key = draw(st.sampled_from(['format', 'version', 'kind']))
        doc[key] = draw(st.one_of(st.sampled_from(['fuzzy_yaw_ros/model', 'fuzzy_yaw_ros/Model',
                                                   'sugeno', 'mamdani', 0, 1, 2, 1.0, True]),
                                  _JSON_VALUE))
        return doc, op
    if op == 'extra':
        dicts = [p for p, v in paths if isinstance(v, dict)]
        node = _node(doc, draw(st.sampled_from([()] + dicts)))
        # A new key: an existing one drawn here would be a replacement, not an extra.
        node[draw(st.text(max_size=6).filter(lambda key: key not in node))] = draw(_JSON_VALUE)
        return doc, op
    if op == 'resize':
        node = _node(doc, draw(st.sampled_from([p for p, v in paths if isinstance(v, list)])))
        if node and draw(st.booleans()):
            del node[draw(st.integers(0, len(node) - 1))]
        else:
            node.append(copy.deepcopy(node[-1]) if node and draw(st.booleans())
                        else draw(_JSON_VALUE))
        return doc, op
    path, _ = draw(st.sampled_from(paths))
    parent = _parent(doc, path)
    if op == 'delete':
        del parent[path[-1]]
    else:
        parent[path[-1]] = draw(_JSON_VALUE)
    return doc, op


_KINDS = ('sugeno', 'mamdani')


@pytest.fixture(scope='module')
def model_documents(scratch):
    """{kind: (model, saved bytes, parsed document)}."""
    out = Quiet()
    for model in MODELS:
        data = _saved(model, scratch)
        out[model.kind] = (model, data, json.loads(data))
    return out


@settings(max_examples=700, **FIXTURES_OK)
@given(st.data())
def test_mutated_model_documents_load_cleanly_or_fail_naming_the_file(model_documents, scratch,
                                                                      data):
    kind = data.draw(st.sampled_from(_KINDS))
    original, _, doc = model_documents[kind]
    mutated, op = data.draw(_document_mutation(doc))
    path = scratch / 'mutated.json'
    path.write_text(json.dumps(mutated))
    model = _load_outcome(path)
    if model is not None and op == 'extra':
        # Extra keys are ignored (the loader reads the fields it knows), so they
        # never change a prediction.
        assert np.array_equal(model.predict(_TYPICAL), original.predict(_TYPICAL))


@settings(max_examples=500, **FIXTURES_OK)
@given(st.data())
def test_damaged_model_bytes_load_cleanly_or_fail_naming_the_file(model_documents, scratch, data):
    _, raw, _ = model_documents[data.draw(st.sampled_from(_KINDS))]
    path = scratch / 'damaged.json'
    path.write_bytes(data.draw(byte_mutation(raw)))
    _load_outcome(path)


def _with_label_range(doc, theta_min, theta_max):
    """
    Return a Mamdani document's label range.

    With the output sets and grid that follow from it.
    """
    with np.errstate(all='ignore'):
        sets, grid = output_sets(theta_min, theta_max), output_grid(theta_min, theta_max)
    m = doc['mamdani']
    m.update(theta_min=theta_min, theta_max=theta_max,
             output_sets=dict(zip(m['output_sets'], sets.tolist())),
             grid=dict(m['grid'], lo=float(grid[0]), hi=float(grid[-1])))


@settings(max_examples=300, **FIXTURES_OK)
@given(st.floats(allow_nan=False), st.floats(allow_nan=False))
def test_mamdani_label_range_of_any_size(model_documents, scratch, theta_min, theta_max):
    """Only the range varies: the output sets and grid match it."""
    doc = copy.deepcopy(model_documents['mamdani'][2])
    _with_label_range(doc, theta_min, theta_max)
    path = scratch / 'range.json'
    path.write_text(json.dumps(doc))
    _load_outcome(path)


def _numeric_paths(doc):
    return [p for p, v in _paths(doc) if isinstance(v, (int, float)) and
            not isinstance(v, bool) and p[0] != 'provenance']


@settings(max_examples=400, **FIXTURES_OK)
@given(st.data())
def test_any_number_of_a_model_file_replaced_by_any_other(model_documents, scratch, data):
    """Coefficients, quantiles, ranges, counts: each may become any JSON number."""
    doc = copy.deepcopy(model_documents[data.draw(st.sampled_from(_KINDS))][2])
    path = data.draw(st.sampled_from(_numeric_paths(doc)))
    _parent(doc, path)[path[-1]] = data.draw(st.one_of(
        st.floats(allow_nan=False, allow_infinity=False), _HUGE, st.integers()))
    file = scratch / 'number.json'
    file.write_text(json.dumps(doc))
    _load_outcome(file)


# Regressions: the smallest inputs of the bugs the tests above found.

def _model_doc(model_documents, kind, change):
    doc = copy.deepcopy(model_documents[kind][2])
    change(doc)
    return doc


@pytest.mark.parametrize('kind,change,field', [
    # Loaded, then predicted inf for typical inputs.
    ('sugeno', lambda d: d['sugeno']['rules'][26].update(s=1e308), r'sugeno\.rules\[26\]\.s'),
    # Output sets and grid consistent with the range: loaded, then predicted NaN.
    ('mamdani', lambda d: _with_label_range(d, -4e305, 35.0), 'mamdani.theta_min'),
])
def test_model_numbers_near_the_float_range_are_refused(model_documents, scratch, kind, change,
                                                        field):
    path = scratch / 'huge.json'
    path.write_text(json.dumps(_model_doc(model_documents, kind, change)))
    with pytest.raises(ModelFileError, match=f"{field}': expected a finite number"):
        load_model(path)


def test_model_number_beyond_the_float_range_is_refused(model_documents, scratch):
    """Check json reads 1e400 as inf: it loaded, and saving the model again raised ValueError."""
    path = scratch / 'overflow.json'
    doc = _model_doc(model_documents, 'sugeno', lambda d: d['provenance'].update(x=1.5))
    text = json.dumps(doc)
    path.write_text(text.replace('1.5', '1e400'))
    with pytest.raises(ModelFileError, match='not valid JSON: number 1e400 is out of the float'):
        load_model(path)
