"""Fuzzed bad input (issue 6): boxes, samples CSVs, model files and recordings.

Random and adversarial values (NaN, inf, huge, negative, empty, wrong types,
truncated bytes, wrong versions, extra and missing keys) must end in a correct
result or the project's own error (a FuzzyYawError naming the file and the
row, column or field), never another exception and never a NaN in an output.
"""

import argparse
import copy
import csv
import io
import json
import math
import re
import shutil
import sqlite3
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from hypothesis.control import currently_in_test_context

import bagkit
from fuzzy_yaw_ros.core import (MamdaniYaw, SugenoYaw, box_features, load_model, model_inputs,
                                save_model)
from fuzzy_yaw_ros.core.features import box_features_one
from fuzzy_yaw_ros.core.mamdani import output_grid, output_sets
from fuzzy_yaw_ros.data.csv_io import (BOX_COLUMNS, COLUMNS, Samples, read_samples_csv,
                                       write_samples_csv)
from fuzzy_yaw_ros.data.sources import add_source_arguments, load_recordings
from fuzzy_yaw_ros.errors import DataFileError, InputError, ModelFileError
from synthetic import synthetic_boxes

_BOXES, _YAW = synthetic_boxes(400, seed=6)
_X = model_inputs(box_features(_BOXES, 640, 480))
MODELS = (SugenoYaw().fit(_X, _YAW), MamdaniYaw().fit(_X, _YAW))
# The file-based tests share module-scoped fixtures and rewrite their files in
# one scratch directory per example, so the function-scoped check does not apply.
_FIXTURES_OK = dict(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


class _Quiet(dict):
    """A fixture value that failure reports show by its keys (the values are long)."""

    def __repr__(self):
        return '<' + ', '.join(self) + '>'


@pytest.fixture(scope='module')
def scratch(tmp_path_factory):
    """One directory for the examples' files (hypothesis reruns a test many times)."""
    return tmp_path_factory.mktemp('fuzz')


def _note(outcome):
    """Count an outcome in the --hypothesis-show-statistics report (inside @given only)."""
    if currently_in_test_context():
        event(outcome)


def _offsets(n):
    """Positions in n bytes, spread over all of them (integers alone favour small ones)."""
    return st.one_of(st.integers(0, n - 1),
                     st.floats(0, 1, exclude_max=True).map(lambda f: int(f * n)))


@st.composite
def _byte_mutation(draw, data):
    """Bytes of a file cut at a random offset, or with random bytes overwritten."""
    if draw(st.booleans(), label='truncate'):
        return data[:draw(_offsets(len(data)), label='cut at')]
    out = bytearray(data)
    for _ in range(draw(st.integers(1, 8), label='changes')):
        at = draw(_offsets(len(out)), label='at')
        out[at:at + 1] = draw(st.binary(min_size=0, max_size=3), label='bytes')
    return bytes(out)


# ---------------------------------------------------------------------------
# 1. box -> features

_ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True)
_EDGE_FLOATS = st.sampled_from([0.0, -0.0, 1.0, -1.0, 5e-324, -5e-324, 2.2e-308, 1e-300,
                                1e300, 1e308, -1e308, 1.7976931348623157e308, math.inf,
                                -math.inf, math.nan, 640.0, 480.0, 639.999999, 1e-3])
_NUMBER = st.one_of(_ANY_FLOAT, _EDGE_FLOATS, st.floats(-50, 5000), st.integers(-10, 5000),
                    st.integers(), st.just(10**400), st.booleans())
_NOT_A_NUMBER = st.one_of(st.none(), st.text(max_size=5), st.just('1.5'), st.just([1.0]),
                          st.just({}), st.just(1j), st.just(b'1'))
_ANY_VALUE = st.one_of(_NUMBER, _NOT_A_NUMBER)


def _check_features(f):
    """Accepted features are finite with a positive area and aspect ratio."""
    f = np.asarray(f, dtype=float)
    assert np.isfinite(f).all()
    assert (f[..., 2] > 0).all() and (f[..., 3] > 0).all()


def _predict_finite(features):
    x = model_inputs(np.asarray(features, dtype=float).reshape(-1, 4))
    for model in MODELS:
        assert np.isfinite(model.predict(x)).all()
        for row in x:
            assert math.isfinite(model.predict_one(*map(float, row)))


def _outcome(fn, *args):
    """('ok', value) or ('error', InputError); any other exception fails the test."""
    try:
        value = fn(*args)
    except InputError as err:
        assert str(err) and '\n' not in str(err)
        _note(f'{fn.__name__}: InputError {err.reason or "(shape)"}')
        return 'error', err
    _note(f'{fn.__name__}: features')
    return 'ok', value


@st.composite
def _numeric_boxes(draw):
    """(box, width, height): a box inside its image, some of the six values then replaced
    by arbitrary numbers (all six now and then)."""
    w = draw(st.one_of(st.integers(1, 5000), st.floats(1e-3, 1e6)), label='width')
    h = draw(st.one_of(st.integers(1, 5000), st.floats(1e-3, 1e6)), label='height')
    x1, x2 = sorted(draw(st.floats(0, 1), label='x') * w for _ in range(2))
    y1, y2 = sorted(draw(st.floats(0, 1), label='y') * h for _ in range(2))
    values = [x1, y1, x2, y2, w, h]
    for i in draw(st.sets(st.integers(0, 5), max_size=6), label='replaced'):
        values[i] = draw(_NUMBER, label=f'value {i}')
    return tuple(values[:4]), values[4], values[5]


@settings(max_examples=1500, deadline=None)
@given(_numeric_boxes())
def test_numeric_boxes_scalar_and_vectorized_agree(case):
    box, width, height = case
    kind_one, one = _outcome(box_features_one, *box, width, height)
    kind_vec, vec = _outcome(box_features, [list(box)], width, height)
    assert kind_one == kind_vec
    if kind_one == 'error':
        assert one.reason == vec.reason
        if all(abs(v) < 1e308 for v in (*box, width, height) if isinstance(v, int)):
            assert str(one) == str(vec)  # (a 10**400 is named by the scalar path only)
        return
    assert one == tuple(vec[0])
    _check_features(vec)
    _predict_finite(vec)


@settings(max_examples=400, deadline=None)
@given(_numeric_boxes(), st.integers(0, 5), _NOT_A_NUMBER, st.lists(_ANY_VALUE, max_size=6))
def test_scalar_path_takes_values_of_any_type(case, at, odd, others):
    """One argument (and maybe more) that is not a number: '1.5' works as float() reads it."""
    box, width, height = case
    values = list(box) + [width, height]
    values[:len(others)] = others
    values[at] = odd
    kind, out = _outcome(box_features_one, *values)
    if kind == 'ok':
        _check_features(out)


def _nested(leaf):
    return st.recursive(leaf, lambda inner: st.lists(inner, max_size=5), max_leaves=24)


_IMAGE_SIZE = st.one_of(_ANY_VALUE, st.lists(_NUMBER, max_size=4),
                        st.lists(st.lists(_NUMBER, max_size=2), max_size=2))


@settings(max_examples=600, deadline=None)
@given(st.one_of(_nested(_ANY_VALUE), st.lists(st.lists(_NUMBER, min_size=4, max_size=4),
                                                 max_size=6),
                 st.sampled_from([np.empty((0, 4)), np.empty(0), np.empty((2, 0)),
                                  np.zeros((1, 1, 4))])),
       _IMAGE_SIZE, _IMAGE_SIZE)
def test_vectorized_path_takes_any_shape_and_type(boxes, width, height):
    kind, out = _outcome(box_features, boxes, width, height)
    if kind == 'ok':
        assert out.ndim == 2 and out.shape[1] == 4
        _check_features(out)
        _predict_finite(out)


def _magnitude(lo, hi):
    """Positive floats spread over decades (10**lo .. 10**hi), subnormals included."""
    return st.floats(lo, hi).map(lambda e: 10.0 ** e).filter(lambda v: v > 0)


@st.composite
def _extreme_valid_boxes(draw):
    """Boxes inside images of any size, of any size down to subnormal pixels."""
    w, h = draw(_magnitude(-300, 308)), draw(_magnitude(-300, 308))
    bw = min(w, draw(_magnitude(-325, 308)))
    bh = min(h, draw(_magnitude(-325, 308)))
    x1 = draw(st.floats(0, 1)) * (w - bw)
    y1 = draw(st.floats(0, 1)) * (h - bh)
    return (x1, y1, x1 + bw, y1 + bh), w, h


@settings(max_examples=800, deadline=None)
@given(_extreme_valid_boxes())
def test_extreme_box_sizes_give_finite_yaws_or_an_input_error(case):
    box, w, h = case
    kind_one, one = _outcome(box_features_one, *box, w, h)
    kind_vec, vec = _outcome(box_features, [box], w, h)
    assert kind_one == kind_vec
    if kind_one == 'ok':
        assert one == tuple(vec[0])
        _check_features(vec)
        _predict_finite(vec)
    else:
        assert one.reason == vec.reason == 'degenerate'


# ---------------------------------------------------------------------------
# 2. samples CSV files

_CSV_ROWS = 8


@pytest.fixture(scope='module')
def valid_csv(tmp_path_factory):
    """Header and rows (lists of strings) of a CSV written by the project's writer."""
    boxes, yaw = _BOXES[:_CSV_ROWS], _YAW[:_CSV_ROWS]
    samples = Samples(box_features(boxes, 640, 480), yaw, boxes,
                      np.tile([640.0, 480.0], (_CSV_ROWS, 1)), np.arange(_CSV_ROWS) / 30.0)
    path = tmp_path_factory.mktemp('csv') / 'samples.csv'
    write_samples_csv(path, samples)
    with open(path, newline='') as handle:
        header, *rows = list(csv.reader(handle))
    assert header == list(COLUMNS) and len(rows) == _CSV_ROWS
    return _Quiet(header=header, rows=rows)


def _csv_text(header, rows, blank_before=()):
    """CSV text; a blank line before each row index in blank_before (readers skip them).

    Lines end in CRLF, so the writer quotes every cell holding a CR or LF.
    """
    out = io.StringIO()
    writer = csv.writer(out, lineterminator='\r\n')
    writer.writerow(header)
    for i, row in enumerate(rows):
        if i in blank_before:
            out.write('\r\n')
        writer.writerow(row)
    return out.getvalue()


def _breaks(cells):
    return sum(len(re.findall('\r\n|\r|\n', cell)) for cell in cells)


def _csv_outcome(path, require_labels=True):
    """The samples read, or the DataFileError message (which names the file, on one line)."""
    try:
        samples = read_samples_csv(path, require_labels=require_labels)
    except DataFileError as err:
        assert str(err).startswith(f'{path}: ') and '\n' not in str(err)
        _note('DataFileError')
        return str(err)
    _note('samples read')
    X = samples.X
    assert len(X) and np.isfinite(X).all() and (X[:, 1:] > 0).all()
    if require_labels:
        assert np.isfinite(samples.yaw_deg).all()
    for known in (samples.boxes, samples.image_size):
        assert known is None or np.isfinite(known).all()
    # NaN stands for an empty optional cell (stamp, c_y, an unrequired label) and
    # only for that: written back, it is an empty cell again.
    again = path.with_name('again.csv')
    write_samples_csv(again, samples)
    back = read_samples_csv(again, require_labels=require_labels)
    for name in ('features', 'yaw_deg', 'stamp'):  # a missing column reads as empty cells
        a, b = (np.full(len(samples), np.nan) if v is None else v
                for v in (getattr(samples, name), getattr(back, name)))
        assert np.array_equal(a, b, equal_nan=True)
    _predict_finite(samples.features)
    return samples


_BAD_CELLS = st.one_of(
    st.sampled_from(['', ' ', 'nan', 'NaN', '-nan', 'inf', '-Infinity', '1e400', '-1e400',
                     '1e308', '-1e308', '0', '-0', '-1', '5e-324', 'abc', 'one', '1,5',
                     '1.2.3', '0x10', 'None', 'true', '\x00', '"', '1\n2', ' 12 ', '1_0']),
    st.text(max_size=6), st.floats().map(repr))


@settings(max_examples=500, **_FIXTURES_OK)
@given(st.data())
def test_mutated_cells_name_their_line_and_column(valid_csv, scratch, data):
    header, rows = valid_csv['header'], valid_csv['rows']
    if data.draw(st.booleans(), label='features only'):  # the other kind of samples CSV
        keep = [j for j, name in enumerate(header) if name not in BOX_COLUMNS]
        header, rows = [header[j] for j in keep], [[r[j] for j in keep] for r in rows]
    rows = [list(r) for r in rows]
    i = data.draw(st.integers(0, _CSV_ROWS - 1), label='row')
    column = data.draw(st.sampled_from(header), label='column')
    text = data.draw(_BAD_CELLS, label='cell')
    rows[i][header.index(column)] = text
    blanks = data.draw(st.sets(st.integers(0, _CSV_ROWS - 1), max_size=2), label='blank lines')
    # The line where the row ends: header, rows and blank lines before it, and the
    # line breaks inside quoted cells up to its own.
    line = 2 + i + sum(b <= i for b in blanks) + sum(_breaks(row) for row in rows[:i + 1])
    path = scratch / 'cells.csv'
    path.write_text(_csv_text(header, rows, blanks), encoding='utf-8')
    require_labels = data.draw(st.booleans(), label='require_labels')
    out = _csv_outcome(path, require_labels)
    if isinstance(out, str):
        assert f'line {line}' in out
        try:
            unparsable = not math.isfinite(float(text))
        except ValueError:
            unparsable = True
        if unparsable:
            assert f'column {column}' in out


_HEADER_OPS = ('drop', 'duplicate', 'extra', 'rename', 'reorder')


@settings(max_examples=300, **_FIXTURES_OK)
@given(st.data())
def test_header_mutations(valid_csv, scratch, data):
    header, rows = valid_csv['header'], valid_csv['rows']
    header, rows = list(header), [list(r) for r in rows]
    op = data.draw(st.sampled_from(_HEADER_OPS), label='op')
    j = data.draw(st.integers(0, len(header) - 1), label='column index')
    name = header[j]
    if op == 'drop':
        del header[j]
        for r in rows:
            del r[j]
    elif op == 'duplicate':
        header.append(name)
        for r in rows:
            r.append(data.draw(st.sampled_from([r[j], '1.0', ''])))
    elif op == 'extra':
        name = data.draw(st.text(st.characters(blacklist_categories=['Cs']), max_size=8).filter(
            lambda n: n.strip() not in COLUMNS), label='extra name')
        header.insert(j, name)
        for r in rows:
            r.insert(j, data.draw(_BAD_CELLS))
    elif op == 'rename':
        header[j] = data.draw(st.sampled_from([name.upper(), f' {name} ', name + '_', '']))
    else:
        order = data.draw(st.permutations(range(len(header))), label='order')
        header = [header[k] for k in order]
        rows = [[r[k] for k in order] for r in rows]
    path = scratch / 'header.csv'
    path.write_text(_csv_text(header, rows), encoding='utf-8')
    out = _csv_outcome(path)
    reference = _reference(valid_csv, scratch)
    if op in ('extra', 'reorder') or (op == 'rename' and header[j].strip() == name):
        # Columns are found by name: neither extra columns nor their order matter.
        assert not isinstance(out, str), out
        assert np.array_equal(out.features, reference.features)
        assert np.array_equal(out.yaw_deg, reference.yaw_deg)
    elif isinstance(out, str):
        assert name in out


def _write(path, text):
    path.write_text(text, encoding='utf-8')
    return path


def _reference(valid_csv, scratch):
    """The samples of the unchanged CSV."""
    text = _csv_text(valid_csv['header'], valid_csv['rows'])
    return read_samples_csv(_write(scratch / 'reference.csv', text))


@settings(max_examples=300, **_FIXTURES_OK)
@given(st.data())
def test_ragged_rows_name_their_line(valid_csv, scratch, data):
    header, rows = valid_csv['header'], valid_csv['rows']
    rows = [list(r) for r in rows]
    i = data.draw(st.integers(0, _CSV_ROWS - 1), label='row')
    if data.draw(st.booleans(), label='shorter'):
        del rows[i][data.draw(st.integers(1, len(header) - 1)):]  # (none left: a blank line)
    else:
        rows[i] += data.draw(st.lists(_BAD_CELLS, min_size=1, max_size=3), label='extra cells')
    out = _csv_outcome(_write(scratch / 'ragged.csv', _csv_text(header, rows)))
    assert isinstance(out, str) and f'line {i + 2 + _breaks(rows[i])}' in out


@settings(max_examples=300, **_FIXTURES_OK)
@given(st.data())
def test_damaged_csv_bytes(valid_csv, scratch, data):
    raw = _csv_text(valid_csv['header'], valid_csv['rows']).encode()
    how = data.draw(st.sampled_from(['truncate', 'bytes', 'bom', 'text', 'binary']), label='how')
    if how == 'truncate':
        raw = raw[:data.draw(_offsets(len(raw)), label='cut at')]
    elif how == 'bytes':
        raw = data.draw(_byte_mutation(raw))
    elif how == 'bom':
        raw = b'\xef\xbb\xbf' + raw
    elif how == 'text':
        raw = data.draw(st.text(), label='text').encode('utf-8', 'surrogatepass')
    else:
        raw = data.draw(st.one_of(st.binary(), st.sampled_from(
            [b'\xff\xfe\x00s', b'\x00' * 20, b'stamp,x1\n\x80\x81', b'\r\r\n',
             b'"unterminated,\n1,2'])), label='bytes')
    path = scratch / 'damaged.csv'
    path.write_bytes(raw)
    out = _csv_outcome(path, data.draw(st.booleans(), label='require_labels'))
    if how == 'bom':
        # A byte-order mark (as spreadsheet programs write) is not part of the first name.
        reference = _reference(valid_csv, scratch)
        assert not isinstance(out, str), out
        assert np.array_equal(out.stamp, reference.stamp)

# ---------------------------------------------------------------------------
# 3. model files


def _saved(model, scratch):
    path = scratch / f'{model.kind}.json'
    save_model(model, path, {'source': 'synthetic', 'seed': 6})
    return path.read_bytes()


# Typical inputs: c_x in [0, 1], area in [1e-4, 0.5], aspect ratio in [0.2, 5].
_TYPICAL = np.array(np.meshgrid(np.linspace(0, 1, 6), np.geomspace(1e-4, 0.5, 5),
                                np.geomspace(0.2, 5, 5))).reshape(3, -1).T


def _load_outcome(path):
    """The loaded model, or None after a ModelFileError that names the file on one line."""
    try:
        model = load_model(path)
    except ModelFileError as err:
        assert str(path) in str(err) and '\n' not in str(err)
        _note('ModelFileError')
        return None
    _note('model loaded')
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
    """(a changed copy of doc, what was done) for the structural mutations."""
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
        node = _node(doc, draw(st.sampled_from([()] + [p for p, v in paths
                                                         if isinstance(v, dict)])))
        node[draw(st.text(max_size=6))] = draw(_JSON_VALUE)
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
def model_files(scratch):
    """{kind: (model, saved bytes, parsed document)}."""
    out = _Quiet()
    for model in MODELS:
        data = _saved(model, scratch)
        out[model.kind] = (model, data, json.loads(data))
    return out


@settings(max_examples=700, **_FIXTURES_OK)
@given(st.data())
def test_mutated_model_documents_load_cleanly_or_fail_naming_the_file(model_files, scratch,
                                                                      data):
    kind = data.draw(st.sampled_from(_KINDS))
    original, _, doc = model_files[kind]
    mutated, op = data.draw(_document_mutation(doc))
    path = scratch / 'mutated.json'
    path.write_text(json.dumps(mutated))
    model = _load_outcome(path)
    if model is not None and op == 'extra':
        # Extra keys are ignored (the loader reads the fields it knows), so they
        # never change a prediction.
        assert np.array_equal(model.predict(_TYPICAL), original.predict(_TYPICAL))


@settings(max_examples=500, **_FIXTURES_OK)
@given(st.data())
def test_damaged_model_bytes_load_cleanly_or_fail_naming_the_file(model_files, scratch, data):
    _, raw, _ = model_files[data.draw(st.sampled_from(_KINDS))]
    path = scratch / 'damaged.json'
    path.write_bytes(data.draw(_byte_mutation(raw)))
    _load_outcome(path)


def _with_label_range(doc, theta_min, theta_max):
    """A Mamdani document's label range, with the output sets and grid that follow from it."""
    with np.errstate(all='ignore'):
        sets, grid = output_sets(theta_min, theta_max), output_grid(theta_min, theta_max)
    m = doc['mamdani']
    m.update(theta_min=theta_min, theta_max=theta_max,
             output_sets=dict(zip(m['output_sets'], sets.tolist())),
             grid=dict(m['grid'], lo=float(grid[0]), hi=float(grid[-1])))


@settings(max_examples=300, **_FIXTURES_OK)
@given(st.floats(allow_nan=False), st.floats(allow_nan=False))
def test_mamdani_label_range_of_any_size(model_files, scratch, theta_min, theta_max):
    """Only the range varies: the output sets and grid match it."""
    doc = copy.deepcopy(model_files['mamdani'][2])
    _with_label_range(doc, theta_min, theta_max)
    path = scratch / 'range.json'
    path.write_text(json.dumps(doc))
    _load_outcome(path)


def _numeric_paths(doc):
    return [p for p, v in _paths(doc) if isinstance(v, (int, float)) and
            not isinstance(v, bool) and p[0] != 'provenance']


@settings(max_examples=400, **_FIXTURES_OK)
@given(st.data())
def test_any_number_of_a_model_file_replaced_by_any_other(model_files, scratch, data):
    """Coefficients, quantiles, ranges, counts: each may become any JSON number."""
    doc = copy.deepcopy(model_files[data.draw(st.sampled_from(_KINDS))][2])
    path = data.draw(st.sampled_from(_numeric_paths(doc)))
    _parent(doc, path)[path[-1]] = data.draw(st.one_of(
        st.floats(allow_nan=False, allow_infinity=False), _HUGE, st.integers()))
    file = scratch / 'number.json'
    file.write_text(json.dumps(doc))
    _load_outcome(file)


# ---------------------------------------------------------------------------
# 4. recordings

# name: (storage, compression) of the recordings fuzzed (zstd compresses each message)
_STORAGES = {'mcap': ('mcap', None), 'sqlite3': ('sqlite3', None),
             'mcap+zstd': ('mcap', 'message'), 'sqlite3+zstd': ('sqlite3', 'message')}


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    """{name: (bag directory, its storage file's bytes, samples)} of a 1 s scene."""
    root = tmp_path_factory.mktemp('bags')
    out = _Quiet()
    for name, (storage, compression) in _STORAGES.items():
        bag = bagkit.write_bag(root / name, bagkit.scene(seconds=1.0), storage=storage,
                               compression=compression)
        samples, _ = _extract(bag, salvage=False)
        out[name] = (bag, _storage_file(bag).read_bytes(), samples)
    return out


def _storage_file(bag):
    return next(p for p in bag.iterdir() if p.suffix in ('.mcap', '.db3'))


def _extract(bag, salvage):
    """(samples, summary) as `fuzzy-yaw extract BAG [--salvage]` reads them."""
    parser = argparse.ArgumentParser()
    add_source_arguments(parser)
    args = parser.parse_args([str(bag)] + (['--salvage'] if salvage else []))
    return load_recordings(args, progress=False)


def _bag_outcome(bag, salvage):
    """(samples, summary), or None after a DataFileError that names the recording on one line."""
    try:
        samples, summary = _extract(bag, salvage)
    except DataFileError as err:
        assert str(bag) in str(err) and '\n' not in str(err), err
        _note(f'salvage={salvage}: DataFileError')
        return None
    _note(f'salvage={salvage}: samples')
    assert len(samples)
    for values in (model_inputs(samples.features), samples.yaw_deg, samples.boxes,
                   samples.image_size, samples.stamp):
        assert np.isfinite(values).all()
    return samples, summary


def _rows(samples):
    """{detection stamp: (c_x, area, aspect_ratio, yaw)}."""
    return {int(t): tuple(x) + (y,) for t, x, y in zip(samples.stamp_ns, samples.X,
                                                       samples.yaw_deg)}


def _copy_bag(bag, scratch, name):
    """An empty copy of the bag directory (metadata.yaml only) at scratch/name."""
    target = scratch / name
    shutil.rmtree(target, ignore_errors=True)
    target.mkdir()
    shutil.copy(bag / 'metadata.yaml', target / 'metadata.yaml')
    return target


@st.composite
def _overwritten(draw, data):
    """data with random byte ranges overwritten (its length kept)."""
    out = bytearray(data)
    for _ in range(draw(st.integers(1, 3), label='ranges')):
        at = draw(_offsets(len(out)), label='at')
        n = draw(st.integers(1, 2000), label='length')
        fill = draw(st.one_of(st.binary(min_size=1, max_size=16), st.just(b'\x00'),
                              st.just(b'\xff')), label='fill')
        out[at:at + n] = (fill * (n // len(fill) + 1))[:len(out[at:at + n])]
    return bytes(out)


def _damaged_copy(bags, scratch, data, name, damage):
    """(original, copy, reference samples): a drawn bag copied with damage(bytes) applied."""
    original, raw, reference = bags[data.draw(st.sampled_from(sorted(_STORAGES)),
                                              label='storage')]
    bag = _copy_bag(original, scratch, name)
    (bag / _storage_file(original).name).write_bytes(damage(raw))
    return original, bag, reference


@settings(max_examples=100, **_FIXTURES_OK)
@given(st.data())
def test_truncated_storage_files_and_salvage(bags, scratch, data):
    """A cut file fails without --salvage; with it, what is read is the original's start."""
    original, bag, reference = _damaged_copy(
        bags, scratch, data, 'truncated', lambda raw: raw[:data.draw(_offsets(len(raw)),
                                                                      label='cut at')])
    if original.name.startswith('mcap') and data.draw(st.booleans(), label='bare .mcap file'):
        bag = bag / _storage_file(original).name
    strict = _bag_outcome(bag, salvage=False)
    if strict is not None:  # (the cut spared everything rosbags reads)
        assert _rows(strict[0]) == _rows(reference)
    salvaged = _bag_outcome(bag, salvage=True)
    if salvaged is not None:
        kept, everything = _rows(salvaged[0]), _rows(reference)
        assert all(everything.get(t) == row for t, row in kept.items())
        assert strict is not None or salvaged[1]['bags'][0]['read_error']


@settings(max_examples=100, **_FIXTURES_OK)
@given(st.data())
def test_overwritten_storage_files(bags, scratch, data):
    _, bag, reference = _damaged_copy(bags, scratch, data, 'overwritten',
                                      lambda raw: data.draw(_overwritten(raw)))
    for salvage in (False, True):
        outcome = _bag_outcome(bag, salvage)
        if outcome is not None:
            assert len(outcome[0]) <= len(reference)


_MSG_TOPICS = ('/detections', '/vicon/uav/uav', '/vicon/ugv/ugv', '/camera/camera_info')


@settings(max_examples=60, **_FIXTURES_OK)
@given(st.data())
def test_messages_with_random_or_cut_payloads(scratch, data):
    """Bags written whole, whose message bytes are garbage: a decoding problem."""
    msgs = bagkit.scene(seconds=0.5)
    topic = data.draw(st.sampled_from(_MSG_TOPICS), label='topic')
    indices = [i for i, m in enumerate(msgs) if m[0] == topic]
    chosen = data.draw(st.lists(st.sampled_from(indices), min_size=1, max_size=4, unique=True),
                       label='messages')
    for i in chosen:
        name, t, msg = msgs[i]
        raw = bytes(bagkit.serialize(msg))
        raw = data.draw(st.one_of(
            _offsets(len(raw)).map(lambda n, raw=raw: raw[:n]),
            st.binary(max_size=len(raw) + 8),
            st.tuples(_offsets(len(raw)), st.binary(min_size=1, max_size=8)).map(
                lambda c, raw=raw: raw[:c[0]] + c[1] + raw[c[0] + len(c[1]):])), label='bytes')
        msgs[i] = (name, t, raw, msg.__msgtype__)
    storage, compression = _STORAGES[data.draw(st.sampled_from(sorted(_STORAGES)),
                                               label='storage')]
    bag = scratch / 'payloads'
    shutil.rmtree(bag, ignore_errors=True)
    bagkit.write_bag(bag, msgs, storage=storage, compression=compression)
    for salvage in (False, True):
        _bag_outcome(bag, salvage)


_YAML_GARBAGE = st.one_of(
    st.text(max_size=40), st.binary(max_size=40).map(lambda b: b.decode('latin-1')),
    st.sampled_from(['', '- 1\n- 2\n', 'rosbag2_bagfile_information: 5\n',
                     'rosbag2_bagfile_information:\n  version: 99\n',
                     'rosbag2_bagfile_information:\n  relative_file_paths: mcap.mcap\n',
                     'rosbag2_bagfile_information:\n  compression_mode: 3\n',
                     'rosbag2_bagfile_information:\n  topics_with_message_count: 7\n',
                     'rosbag2_bagfile_information: {storage_identifier: nope}\n',
                     ': : :\n', '{{{{', '\t- x']))


@settings(max_examples=100, **_FIXTURES_OK)
@given(st.data())
def test_garbage_metadata(bags, scratch, data):
    original, raw, _ = bags[data.draw(st.sampled_from(sorted(_STORAGES)), label='storage')]
    bag = _copy_bag(original, scratch, 'metadata')
    (bag / _storage_file(original).name).write_bytes(
        raw if data.draw(st.booleans(), label='intact storage') else raw[:len(raw) // 2])
    meta = (original / 'metadata.yaml').read_text()
    if data.draw(st.booleans(), label='replace whole'):
        meta = data.draw(_YAML_GARBAGE, label='metadata')
    else:
        lines = meta.splitlines()
        i = data.draw(st.integers(0, len(lines) - 1), label='line')
        lines[i] = data.draw(_YAML_GARBAGE, label='line text')
        meta = '\n'.join(lines)
    (bag / 'metadata.yaml').write_text(meta, encoding='utf-8', errors='surrogatepass')
    for salvage in (False, True):
        _bag_outcome(bag, salvage)


@settings(max_examples=100, **_FIXTURES_OK)
@given(st.lists(st.sampled_from(['a.mcap', 'b.mcap', 'c.db3', 'notes.txt', 'metadata.yml',
                                 'sub/']), max_size=3, unique=True),
       st.binary(max_size=64), st.booleans())
def test_directories_that_hold_no_bag(scratch, names, content, salvage):
    bag = scratch / 'nobag'
    shutil.rmtree(bag, ignore_errors=True)
    bag.mkdir()
    for name in names:
        if name.endswith('/'):
            (bag / name).mkdir()
        else:
            (bag / name).write_bytes(content)
    assert _bag_outcome(bag, salvage) is None


# ---------------------------------------------------------------------------
# Regressions: the smallest inputs of the bugs the tests above found.

def test_image_whose_area_underflows_is_a_degenerate_box():
    """box_features_one raised ZeroDivisionError (W*H == 0.0); box_features warned."""
    box, size = (0.0, 0.0, 1e-24, 1e-300), (1e-24, 1e-300)
    with pytest.raises(InputError, match='features are not finite') as one:
        box_features_one(*box, *size)
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        with pytest.raises(InputError, match='features are not finite') as vec:
            box_features([box], *size)
    assert one.value.reason == vec.value.reason == 'degenerate'


def test_image_of_the_largest_float_size_warns_of_no_overflow():
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        f = box_features([[0.0, 0.0, 1.0, 1.0]], 1.7976931348623157e308, 1.0)
    assert np.isfinite(f).all()


@pytest.mark.parametrize('call', [
    lambda: box_features_one(None, 0, 1, 1, 10, 10),               # was TypeError
    lambda: box_features_one('a', 0, 1, 1, 10, 10),                # was TypeError
    lambda: box_features_one(0, 0, 1, 1, 10**400, 10),             # was OverflowError
    lambda: box_features([[0, 0, 1, 1]], 10**400, 10),             # was OverflowError
    lambda: box_features([[0, 0, 1, 10**5000]], 10, 10),           # (and too long to print)
    lambda: box_features([[0, 0, 1, 1], [0, 0, 1]], 10, 10),       # was ValueError (ragged)
    lambda: box_features([[0, 0, 1, 1]], [10, 10], 10),            # was ValueError (broadcast)
    lambda: box_features([['a', 0, 1, 1]], 10, 10),                # was ValueError
])
def test_values_that_are_not_numbers_are_input_errors(call):
    with pytest.raises(InputError, match='must be real numbers'):
        call()


@pytest.mark.parametrize('box,size', [
    ((0.0, 0.0, 1.0, 1e307), (1.0, 1e307)),      # aspect ratio 1e307: Sugeno said inf
    ((0.0, 0.0, 1e10, 5e-324), (1e10, 1e-300)),  # aspect ratio 0.0 (underflow) was accepted
])
def test_boxes_that_are_lines_are_degenerate(box, size):
    with pytest.raises(InputError, match='a line, not a box') as one:
        box_features_one(*box, *size)
    with pytest.raises(InputError, match='a line, not a box') as vec:
        box_features([box], *size)
    assert str(one.value) == str(vec.value) and one.value.reason == 'degenerate'


def test_the_tallest_accepted_box_gives_finite_yaws():
    _predict_finite(box_features([[0.0, 0.0, 1.0, 1e9]], 1.0, 1e9))


def _model_doc(model_files, kind, change):
    doc = copy.deepcopy(model_files[kind][2])
    change(doc)
    return doc


@pytest.mark.parametrize('kind,change,field', [
    # Loaded, then predicted inf for typical inputs.
    ('sugeno', lambda d: d['sugeno']['rules'][26].update(s=1e308), r'sugeno\.rules\[26\]\.s'),
    # Output sets and grid consistent with the range: loaded, then predicted NaN.
    ('mamdani', lambda d: _with_label_range(d, -4e305, 35.0), 'mamdani.theta_min'),
])
def test_model_numbers_near_the_float_range_are_refused(model_files, scratch, kind, change,
                                                        field):
    path = scratch / 'huge.json'
    path.write_text(json.dumps(_model_doc(model_files, kind, change)))
    with pytest.raises(ModelFileError, match=f"{field}': expected a finite number"):
        load_model(path)


def test_model_number_beyond_the_float_range_is_refused(model_files, scratch):
    """json reads 1e400 as inf: it loaded, and saving the model again raised ValueError."""
    path = scratch / 'overflow.json'
    text = json.dumps(_model_doc(model_files, 'sugeno', lambda d: d['provenance'].update(x=1.5)))
    path.write_text(text.replace('1.5', '1e400'))
    with pytest.raises(ModelFileError, match='not valid JSON: number 1e400 is out of the float'):
        load_model(path)


def _reads(scratch, text, **kw):
    path = _write(scratch / 'regression.csv', text)
    return path, read_samples_csv(path, **kw)


_CSV_HEAD = 'stamp,x1,y1,x2,y2,image_width,image_height,yaw_deg\n'
_CSV_ROW = '0.5,10,10,20,30,640,480,1.5\n'


def test_csv_byte_order_mark_is_not_part_of_the_first_column(scratch):
    """The stamp column was named '\\ufeffstamp' and silently lost."""
    _, samples = _reads(scratch, '\ufeff' + _CSV_HEAD + _CSV_ROW)
    assert samples.stamp.tolist() == [0.5]


def test_csv_errors_name_the_line_after_blank_lines(scratch):
    """Blank lines are skipped: the error named line 3 for the bad row on line 4."""
    with pytest.raises(DataFileError, match='line 4, column yaw_deg: not a number'):
        _reads(scratch, _CSV_HEAD + _CSV_ROW + '\n' + _CSV_ROW.replace('1.5', 'x'))


def test_csv_column_named_twice_is_an_error(scratch):
    """The last of the two silently won."""
    with pytest.raises(DataFileError, match='line 1: column.* named twice: x1'):
        _reads(scratch, _CSV_HEAD.replace('\n', ',x1\n') + _CSV_ROW.replace('\n', ',99\n'))


def test_csv_row_with_more_fields_than_the_header_is_an_error(scratch):
    """A decimal comma: yaw_deg '1,5' was read as 1.0 and the 5 dropped."""
    with pytest.raises(DataFileError, match='line 2: 9 fields, the header has 8'):
        _reads(scratch, _CSV_HEAD + _CSV_ROW.replace('1.5', '1,5'))


def test_csv_feature_only_samples_and_empty_stamps_survive_a_round_trip(scratch):
    """Written back, box columns were empty (unreadable) and an empty stamp was 'nan'."""
    path, samples = _reads(scratch, 'stamp,c_x,area,aspect_ratio,yaw_deg\n,0.5,0.01,1.0,2.0\n')
    write_samples_csv(path, samples)
    again = read_samples_csv(path)
    assert np.array_equal(again.features, samples.features, equal_nan=True)
    assert np.isnan(again.stamp).all()


def test_csv_feature_beyond_what_a_box_gives_is_an_error(scratch):
    """c_x 1e308 was accepted and the Sugeno model predicted an infinite yaw."""
    with pytest.raises(DataFileError, match=r'line 2, column c_x: 1e\+308 is outside'):
        _reads(scratch, 'c_x,area,aspect_ratio,yaw_deg\n1e308,0.01,1.0,2.0\n')


def test_csv_disagreeing_feature_is_named_in_plain_numbers(scratch):
    """The message read 'np.float64(0.9) does not match the box (np.float64(0.0234375))'."""
    with pytest.raises(DataFileError, match=r'column c_x: 0\.9 does not match the box '
                                            r'\(0\.0234375\)'):
        _reads(scratch, _CSV_HEAD.replace('yaw_deg', 'c_x,area,aspect_ratio,yaw_deg')
               + _CSV_ROW.replace('480,', '480,0.9,0.00065,2.0,'))


def _salvage_bag(bags, scratch, kind='mcap'):
    """A copy of a fuzzed bag whose storage file is cut in half, so only a salvage reads it."""
    original, raw, _ = bags[kind]
    bag = _copy_bag(original, scratch, 'regression')
    (bag / _storage_file(original).name).write_bytes(raw[:len(raw) // 2])
    return bag, bag / _storage_file(original).name


def _refused_sqlite_bag(bags, scratch, kind, sql):
    """A copy of a sqlite3 bag changed by `sql`, whose metadata.yaml rosbags refuses
    (version 99), so that only a salvage reads its storage file."""
    bag, db = _salvage_bag(bags, scratch, kind)
    db.write_bytes(bags[kind][1])
    with sqlite3.connect(db) as con:
        con.executescript(sql)
    con.close()
    meta = (bag / 'metadata.yaml').read_text()
    assert '\n  version: 9\n' in meta
    (bag / 'metadata.yaml').write_text(meta.replace('\n  version: 9\n', '\n  version: 99\n'))
    return bag


@pytest.mark.parametrize('meta', [
    'rosbag2_bagfile_information: 5\n',                                     # AttributeError
    'rosbag2_bagfile_information:\n  compression_mode: 3\n',                # AttributeError
    'rosbag2_bagfile_information:\n  topics_with_message_count: 7\n',       # TypeError
    'rosbag2_bagfile_information:\n  relative_file_paths: mcap.mcap\n',     # IsADirectoryError
])
def test_salvage_reads_past_garbage_metadata(bags, scratch, meta):
    bag, _ = _salvage_bag(bags, scratch)
    (bag / 'metadata.yaml').write_text(meta)
    samples, summary = _bag_outcome(bag, salvage=True)
    assert summary['bags'][0]['read_error']


def test_salvage_of_a_sqlite_file_claiming_terabytes(bags, scratch):
    """The header's page count padded the copy in memory: MemoryError."""
    bag, db = _salvage_bag(bags, scratch, 'sqlite3')
    data = bytearray(db.read_bytes())
    data[18:20] = b'\xff\xff'     # an unsupported file format: rosbags cannot open it
    data[28:32] = b'\xff' * 4     # 2**32 - 1 pages of 64 KiB
    db.write_bytes(bytes(data))
    assert _bag_outcome(bag, salvage=True) is None


@pytest.mark.parametrize('sql', [
    "UPDATE messages SET data = 'text' WHERE id = 5",   # TypeError in the pose fast path
    "UPDATE messages SET data = 7 WHERE id = 5",        # TypeError
    "UPDATE messages SET timestamp = 'x' WHERE id = 5",  # TypeError in the summary
])
@pytest.mark.parametrize('salvage', [False, True])
def test_sqlite_cells_of_another_type(bags, scratch, sql, salvage):
    original = bags['sqlite3'][0]
    bag = scratch / 'typed'
    shutil.rmtree(bag, ignore_errors=True)
    shutil.copytree(original, bag)
    with sqlite3.connect(_storage_file(bag)) as con:
        con.execute(sql)
    con.close()
    outcome = _bag_outcome(bag, salvage)
    assert salvage == (outcome is not None)


def test_salvage_of_a_sqlite_file_with_a_topic_name_null(bags, scratch):
    """Sorting the topics raised TypeError (None < str)."""
    bag = _refused_sqlite_bag(bags, scratch, 'sqlite3', (
        'CREATE TABLE t AS SELECT * FROM topics; DROP TABLE topics; '
        'ALTER TABLE t RENAME TO topics; UPDATE topics SET name = NULL WHERE id = 2'))
    assert _bag_outcome(bag, salvage=True) is None  # topic 2 (a pose stream) is gone


def test_salvage_of_a_sqlite_schema_with_invalid_utf8(bags, scratch):
    """sqlite3's error naming the damaged table could not be decoded: UnicodeDecodeError."""
    bag, db = _salvage_bag(bags, scratch, 'sqlite3')
    data = bytearray(bags['sqlite3'][1])
    data[data.find(b'message_definitionsmessage_definitions')] = 0xe0
    db.write_bytes(bytes(data))
    assert _bag_outcome(bag, salvage=True) is None


def test_salvage_of_a_message_that_does_not_decompress(bags, scratch):
    """A zstd error escaped the salvage of a message-compressed sqlite3 bag."""
    bag = _refused_sqlite_bag(bags, scratch, 'sqlite3+zstd',
                              "UPDATE messages SET data = X'28b52ffd00' WHERE id = 100")
    samples, summary = _bag_outcome(bag, salvage=True)
    assert 'ZstdError' in summary['bags'][0]['read_error']


def test_topic_type_with_a_line_break_stays_on_one_line(bags, scratch):
    """metadata.yaml with a folded type made the missing-topic error two lines."""
    original = bags['mcap'][0]
    bag = _copy_bag(original, scratch, 'folded')
    shutil.copy(_storage_file(original), bag)
    meta = (original / 'metadata.yaml').read_text()
    (bag / 'metadata.yaml').write_text(meta.replace(
        'type: sensor_msgs/msg/CameraInfo', 'type: "sensor_msgs/msg/CameraInfo\\nX"'))
    with pytest.raises(DataFileError, match=r'CameraInfo\\nX') as info:
        _extract(bag, salvage=False)
    assert '\n' not in str(info.value)


def test_salvage_of_a_cut_mcap_chunk_with_a_message_that_does_not_decompress(bags, scratch):
    """A cut chunk has no checksum to check: a zstd error escaped the salvage."""
    bag, mcap = _salvage_bag(bags, scratch, 'mcap+zstd')
    data = bytearray(bags['mcap+zstd'][1])
    frames = [m.start() for m in re.finditer(re.escape(b'\x28\xb5\x2f\xfd'), data)]  # zstd
    data[frames[120] + 4:frames[120] + 12] = b'\xff' * 8  # the 121st message
    mcap.write_bytes(bytes(data[:frames[150]]))  # a cut inside the (only) chunk
    samples, summary = _bag_outcome(bag, salvage=True)
    assert 'ZstdError' in summary['bags'][0]['read_error']
