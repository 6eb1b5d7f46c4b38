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

"""One ownership rule for output directories: a marker, and a refusal before any work."""

import json
import os

from fuzzy_yaw_ros import __version__
from fuzzy_yaw_ros.cli import main
from fuzzy_yaw_ros.errors import OutputDirError
from fuzzy_yaw_ros.outdir import check_out_dir, MARKER, owner
from optional import need
import pytest
from synthetic import write_csv


def test_the_rule(tmp_path):
    check_out_dir(tmp_path / 'new', 'fly')           # does not exist: fine
    empty = tmp_path / 'empty'
    empty.mkdir()
    check_out_dir(empty, 'fly')
    mine = tmp_path / 'mine'
    mine.mkdir()
    (mine / 'notes.txt').write_text('keep me')
    with pytest.raises(OutputDirError, match=r'not a fly output \(no \.fuzzy-yaw-output\.json: '
                       "a user's or another tool's directory"
                       r'\); refusing to replace it \(--force replaces it\)'):
        check_out_dir(mine, 'fly')
    check_out_dir(mine, 'fly', force=True)
    (mine / MARKER).write_text(json.dumps({'command': 'benchmark', 'fuzzy_yaw_ros': '0'}))
    assert owner(mine) == 'benchmark'
    check_out_dir(mine, 'benchmark')
    with pytest.raises(OutputDirError, match='not a transfer output .a `fuzzy-yaw benchmark` '
                       'output.'):
        check_out_dir(mine, 'transfer')
    (mine / MARKER).write_text('{broken')
    assert owner(mine) is None
    with pytest.raises(OutputDirError, match='exists and is not a directory'):
        check_out_dir(mine / 'notes.txt', 'fly', force=True)
    with pytest.raises(OutputDirError, match='parent directory .* does not exist'):
        check_out_dir(tmp_path / 'no' / 'such', 'fly')


def _benchmark(tmp_path, out, *extra):
    csv = tmp_path / 'samples.csv'
    if not csv.exists():
        write_csv(csv, n=120)
    return main(['benchmark', '--csv', str(csv), '--splits', '1', '--models', 'sugeno',
                 '--out', str(out), '--min-timing-seconds', '0', *extra])


def test_commands_refuse_each_others_outputs_before_any_work(tmp_path, capsys, monkeypatch):
    need('matplotlib')
    need('sklearn')
    bench = tmp_path / 'bench_out'
    assert _benchmark(tmp_path, bench) == 0
    marker = json.loads((bench / MARKER).read_text())
    assert marker == {'command': 'benchmark', 'fuzzy_yaw_ros': __version__}
    before = sorted(os.listdir(bench))
    capsys.readouterr()

    from fuzzy_yaw_ros.cli import fly
    from fuzzy_yaw_ros.eval import transfer

    def no_work(*args, **kwargs):
        raise AssertionError('work started before the --out check')
    monkeypatch.setattr(fly, 'fly', no_work)
    monkeypatch.setattr(transfer, '_load', no_work)
    assert main(['fly', '--out', str(bench), '--seconds', '2', '--controllers', 'none']) == 2
    assert capsys.readouterr().err.strip() == (
        f'fuzzy-yaw fly: error: --out {bench}: not a fly output (a `fuzzy-yaw benchmark` '
        'output); refusing to replace it (--force replaces it)')
    a, b = write_csv(tmp_path / 'a.csv', n=60), write_csv(tmp_path / 'b.csv', n=60, seed=1)
    assert main(['transfer', str(a), str(b), '--out', str(bench)]) == 2
    assert 'not a transfer output (a `fuzzy-yaw benchmark` output)' in capsys.readouterr().err
    assert sorted(os.listdir(bench)) == before

    # The benchmark replaces its own output; another one's only with --force.
    (bench / 'stale.txt').write_text('older run')
    assert _benchmark(tmp_path, bench) == 0 and not (bench / 'stale.txt').exists()
    (bench / MARKER).write_text(json.dumps({'command': 'fly', 'fuzzy_yaw_ros': __version__}))
    assert _benchmark(tmp_path, bench) == 2
    assert 'not a benchmark output (a `fuzzy-yaw fly` output)' in capsys.readouterr().err
    assert _benchmark(tmp_path, bench, '--force') == 0
    assert owner(bench) == 'benchmark'


def test_transfer_refuses_a_recording_folder_before_reading_anything(
        tmp_path, capsys, monkeypatch):
    from fuzzy_yaw_ros.eval import transfer
    bag = tmp_path / 'bag'
    bag.mkdir()
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: {}\n')
    monkeypatch.setattr(transfer, '_load', lambda *a: pytest.fail('read before the check'))
    assert main(['transfer', 'x.csv', 'y.csv', '--out', str(bag)]) == 2
    assert "not a transfer output (no .fuzzy-yaw-output.json: a user's" in capsys.readouterr().err
    assert os.listdir(bag) == ['metadata.yaml']


def test_extract_out_dir_follows_the_rule_and_adds_to_its_own_folder(
        tmp_path, capsys, monkeypatch):
    import bagkit
    from fuzzy_yaw_ros.data import jobs
    a = bagkit.write_bag(tmp_path / 'a', bagkit.scene(seconds=2.0))
    b = bagkit.write_bag(tmp_path / 'b', bagkit.scene(seconds=2.0, ugv=(4.0, 1.0)))
    mine = tmp_path / 'mine'
    mine.mkdir()
    (mine / 'notes.txt').write_text('keep me')
    real = jobs.extract_each
    monkeypatch.setattr(jobs, 'extract_each', lambda *a, **k: pytest.fail('read before the check'))
    assert main(['extract', str(a), '--out-dir', str(mine)]) == 2
    assert capsys.readouterr().err.strip() == (
        f'fuzzy-yaw extract: error: --out-dir {mine}: not an extract output (no '
        ".fuzzy-yaw-output.json: a user's or another tool's directory); refusing to write "
        'into it (--force writes into it)')
    assert os.listdir(mine) == ['notes.txt']
    (tmp_path / 'bench').mkdir()
    (tmp_path / 'bench' / MARKER).write_text(json.dumps({'command': 'benchmark'}))
    assert main(['extract', str(a), '--out-dir', str(tmp_path / 'bench')]) == 2
    assert 'not an extract output (a `fuzzy-yaw benchmark` output)' in capsys.readouterr().err
    assert os.listdir(tmp_path / 'bench') == [MARKER]

    monkeypatch.setattr(jobs, 'extract_each', real)
    each = tmp_path / 'each'   # one recording per run, as a job array's tasks do
    assert main(['extract', str(a), '--out-dir', str(each)]) == 0
    assert owner(each) == 'extract'
    assert main(['extract', str(b), '--out-dir', str(each)]) == 0
    assert sorted(os.listdir(each)) == sorted([MARKER, 'a.csv', 'b.csv'])
    assert main(['extract', str(a), '--out-dir', str(mine), '--force']) == 0
    assert sorted(os.listdir(mine)) == sorted([MARKER, 'a.csv', 'notes.txt'])
