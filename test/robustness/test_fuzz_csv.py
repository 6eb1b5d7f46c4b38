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
Fuzzed samples CSV files: mutated cells, headers, ragged rows and damaged bytes.

Every file reads correctly or fails with a DataFileError naming the file, the
line and, where there is one, the column.
"""

import csv
import io
import math
import re

from fuzzing import BOXES, byte_mutation, FIXTURES_OK, note, offsets, predict_finite, Quiet, YAW
from fuzzy_yaw_ros.core import box_features
from fuzzy_yaw_ros.data.cameras import CAMERA_COLUMNS
from fuzzy_yaw_ros.data.csv_io import (BOX_COLUMNS, COLUMNS, read_samples_csv, Samples,
                                       write_samples_csv)
from fuzzy_yaw_ros.errors import DataFileError
import numpy as np
from optional import need
import pytest

hypothesis = need('hypothesis')
given, settings, st = hypothesis.given, hypothesis.settings, hypothesis.strategies

_CSV_ROWS = 8


@pytest.fixture(scope='module')
def valid_csv(tmp_path_factory):
    """Header and rows (lists of strings) of a CSV written by the project's writer."""
    boxes, yaw = BOXES[:_CSV_ROWS], YAW[:_CSV_ROWS]
    samples = Samples(box_features(boxes, 640, 480), yaw, boxes,
                      np.tile([640.0, 480.0], (_CSV_ROWS, 1)), np.arange(_CSV_ROWS) / 30.0)
    path = tmp_path_factory.mktemp('csv') / 'samples.csv'
    write_samples_csv(path, samples)
    with open(path, newline='') as handle:
        header, *rows = list(csv.reader(handle))
    assert header == list(COLUMNS) and len(rows) == _CSV_ROWS
    return Quiet(header=header, rows=rows)


def _csv_text(header, rows, blank_before=()):
    """
    CSV text; a blank line before each row index in blank_before (readers skip them).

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
    """
    Return the samples read, or the DataFileError message.

    The message names the file on one line.
    """
    try:
        samples = read_samples_csv(path, require_labels=require_labels)
    except DataFileError as err:
        assert str(err).startswith(f'{path}: ') and '\n' not in str(err)
        note('DataFileError')
        return str(err)
    note('samples read')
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
    predict_finite(samples.features)
    return samples


_BAD_CELLS = st.one_of(
    st.sampled_from(['', ' ', 'nan', 'NaN', '-nan', 'inf', '-Infinity', '1e400', '-1e400',
                     '1e308', '-1e308', '0', '-0', '-1', '5e-324', 'abc', 'one', '1,5',
                     '1.2.3', '0x10', 'None', 'true', '\x00', '"', '1\n2', ' 12 ', '1_0']),
    st.text(max_size=6), st.floats().map(repr))


@settings(max_examples=500, **FIXTURES_OK)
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


@settings(max_examples=300, **FIXTURES_OK)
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
            lambda n: n.strip() not in COLUMNS + CAMERA_COLUMNS), label='extra name')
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
    """Return the samples of the unchanged CSV."""
    text = _csv_text(valid_csv['header'], valid_csv['rows'])
    return read_samples_csv(_write(scratch / 'reference.csv', text))


@settings(max_examples=300, **FIXTURES_OK)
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


@settings(max_examples=300, **FIXTURES_OK)
@given(st.data())
def test_damaged_csv_bytes(valid_csv, scratch, data):
    raw = _csv_text(valid_csv['header'], valid_csv['rows']).encode()
    how = data.draw(st.sampled_from(['truncate', 'bytes', 'bom', 'text', 'binary']), label='how')
    if how == 'truncate':
        raw = raw[:data.draw(offsets(len(raw)), label='cut at')]
    elif how == 'bytes':
        raw = data.draw(byte_mutation(raw))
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


# Regressions: the smallest inputs of the bugs the tests above found.

def _reads(scratch, text, **kw):
    path = _write(scratch / 'regression.csv', text)
    return path, read_samples_csv(path, **kw)


_CSV_HEAD = 'stamp,x1,y1,x2,y2,image_width,image_height,yaw_deg\n'
_CSV_ROW = '0.5,10,10,20,30,640,480,1.5\n'


def test_csv_byte_order_mark_is_not_part_of_the_first_column(scratch):
    r"""The stamp column was named '\ufeffstamp' and silently lost."""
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
