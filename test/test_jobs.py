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

"""-j N: recordings in worker processes give what -j 1 gives; --out-dir; several CSVs."""

import json
from pathlib import Path

import bagkit
from fuzzy_yaw_ros.cli import main
from fuzzy_yaw_ros.errors import DataFileError, WorkerLostError
from fuzzy_yaw_ros.parallel import run_tasks
import numpy as np
import pytest


def _square(x):
    return x * x


def _fails_on_two(x):
    if x == 2:
        raise DataFileError(f'task {x} failed')
    return x


def test_run_tasks_keeps_the_order_and_raises_the_first_failure():
    assert run_tasks(_square, [(k,) for k in range(5)], jobs=2) == [0, 1, 4, 9, 16]
    assert run_tasks(_square, [(3,)], jobs=2) == [9]  # one task: no worker process
    with pytest.raises(DataFileError, match='task 2 failed'):
        run_tasks(_fails_on_two, [(k,) for k in range(4)], jobs=2)


def _with_pid(x):
    import os
    return x, os.getpid()


def test_with_a_cost_this_process_takes_tasks_too_the_costliest_first():
    import os
    out = run_tasks(_with_pid, [(k,) for k in range(6)], jobs=2, cost=[1, 6, 2, 5, 3, 4])
    assert [x for x, _ in out] == list(range(6))  # results in task order
    here = {x for x, pid in out if pid == os.getpid()}
    # The worker is handed the costliest (1); this process starts on the next (3).
    assert 3 in here and 1 not in here
    with pytest.raises(DataFileError, match='task 2 failed'):
        run_tasks(_fails_on_two, [(k,) for k in range(4)], jobs=2, cost=[1, 1, 1, 1])


def _held_in_a_worker(x, parent, flag, others):
    """In a worker: wait until `flag` exists. Here: after `others` tasks, create it."""
    import os
    import time
    flag = Path(flag)
    if os.getpid() != parent:
        deadline = time.monotonic() + 60
        while not flag.exists() and time.monotonic() < deadline:
            time.sleep(0.01)
        return x, 'worker'
    ran = flag.with_suffix('.ran')
    count = (int(ran.read_text()) if ran.exists() else 0) + 1
    ran.write_text(str(count))
    if count == others:
        flag.touch()
    return x, 'here'


def test_no_task_waits_behind_a_busy_worker_while_this_process_is_free(tmp_path):
    import os
    # The worker is held on its first task until this process has run all the others:
    # none may be queued behind it (before, a worker was handed two, and this process
    # then idled while the worker ran them one after the other).
    tasks = [(k, os.getpid(), str(tmp_path / 'release'), 5) for k in range(6)]
    out = run_tasks(_held_in_a_worker, tasks, jobs=2, cost=[6, 5, 4, 3, 2, 1])
    assert [x for x, _ in out] == list(range(6))
    assert [x for x, where in out if where == 'worker'] == [0]   # the costliest, alone


def _kills_its_worker(name, parent):
    """In a worker: end the worker process at once (as the OOM killer would)."""
    import os
    import signal
    if os.getpid() != parent:
        os.kill(os.getpid(), signal.SIGKILL)
    return name


def test_a_worker_process_that_dies_is_an_error_naming_its_task():
    import os
    tasks = [(f'rec{k}.mcap', os.getpid()) for k in range(4)]
    for cost in ([4, 3, 2, 1], None):   # this process beside the worker, and workers only
        with pytest.raises(WorkerLostError, match=r'-j: rec0\.mcap: its worker process ended '
                           r'without its result'):
            run_tasks(_kills_its_worker, tasks, jobs=2, cost=cost)


def _here_after_the_worker(x, parent, flag):
    """In a worker: create `flag`. Here: wait for it, then take 0.3 s."""
    import os
    import time
    flag = Path(flag)
    if os.getpid() != parent:
        flag.touch()
        return x
    deadline = time.monotonic() + 60
    while not flag.exists() and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.3)
    return x


@pytest.mark.filterwarnings('ignore::pytest.PytestUnhandledThreadExceptionWarning')
def test_a_task_whose_feeding_thread_ends_without_it_is_an_error_not_a_wait(tmp_path,
                                                                            monkeypatch):
    import os
    import threading
    from fuzzy_yaw_ros import parallel
    new_pool = parallel._pool

    class LosesTheSecond:  # the worker's second task is taken, never handed over
        def __init__(self, pool):
            self.pool, self.calls = pool, 0

        def submit(self, *args):
            self.calls += 1
            if self.calls == 2:
                raise SystemExit  # ends the feeding thread quietly, its task held
            return self.pool.submit(*args)

        def __getattr__(self, name):
            return getattr(self.pool, name)
    monkeypatch.setattr(parallel, '_pool',
                        lambda n, fork=False: LosesTheSecond(new_pool(n, fork)))
    tasks = [(k, os.getpid(), str(tmp_path / 'flag')) for k in range(5)]
    outcome = []

    def run():
        try:
            outcome.append(run_tasks(_here_after_the_worker, tasks, jobs=2, cost=[1] * 5))
        except Exception as exc:
            outcome.append(exc)
    runner = threading.Thread(target=run, daemon=True)
    runner.start()
    runner.join(60)
    assert outcome, 'run_tasks still waits for a task nobody holds'
    assert isinstance(outcome[0], WorkerLostError), outcome
    assert 'the thread feeding its worker ended without its result' in str(outcome[0])


@pytest.fixture(scope='module')
def three_bags(tmp_path_factory):
    root = tmp_path_factory.mktemp('jobs')
    return [bagkit.write_bag(root / 'a', bagkit.scene(seconds=2.0)),
            bagkit.write_bag(root / 'b', bagkit.scene(seconds=2.0, ugv=(4.0, 1.0)),
                             storage='sqlite3'),
            bagkit.write_bag(root / 'c', bagkit.scene(seconds=2.0, uav=(0.5, 0.2, 0.3)))]


def _run(argv, capsys):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert rc == 0, err
    return out, err


def test_extract_with_workers_writes_what_one_process_writes(three_bags, tmp_path, capsys):
    outputs = {}
    for jobs in (1, 2):
        csv, summary = tmp_path / f'j{jobs}.csv', tmp_path / f'j{jobs}.json'
        _, err = _run(['extract', *three_bags, '--out', csv, '--summary-json', summary,
                       '-j', jobs], capsys)
        outputs[jobs] = (csv.read_bytes(), summary.read_bytes(), err)
    assert outputs[1] == outputs[2]
    assert json.loads(outputs[1][1])['used'] == 3 * 59
    assert outputs[2][0].split(b'\n')[0].endswith(b'camera_z_m,uav_z_m')   # platform kept


def test_joined_samples_keep_the_platform_columns_unknown_where_a_part_has_none():
    from fuzzy_yaw_ros.data.csv_io import Samples
    from fuzzy_yaw_ros.data.jobs import join_samples
    import numpy as np
    a = Samples(features=np.zeros((2, 4)), platform=np.arange(12.0).reshape(2, 6))
    b = Samples(features=np.zeros((1, 4)))
    joined = join_samples([a, b]).platform
    assert joined[:2].tolist() == a.platform.tolist() and np.isnan(joined[2]).all()
    assert join_samples([b, b]).platform is None


def test_out_dir_writes_one_csv_per_recording_and_fit_reads_them(three_bags, tmp_path, capsys):
    _run(['extract', *three_bags, '--out', tmp_path / 'all.csv', '-j', 1], capsys)
    _run(['extract', *three_bags, '--out-dir', tmp_path / 'each', '-j', 2], capsys)
    files = sorted((tmp_path / 'each').glob('*.csv'))
    assert [f.name for f in files] == ['a.csv', 'b.csv', 'c.csv']
    assert len(list((tmp_path / 'each').iterdir())) == 4   # and the extract marker
    header, *rows = (tmp_path / 'all.csv').read_text().splitlines()
    each = [f.read_text().splitlines() for f in files]
    assert all(e[0] == header for e in each)
    assert [r for e in each for r in e[1:]] == rows
    models = {}
    for name, csv in (('one', [tmp_path / 'all.csv']), ('several', files)):
        _run(['fit', '--model', 'sugeno', '--csv', *csv, '--out', tmp_path / f'{name}.json'],
             capsys)
        models[name] = json.loads((tmp_path / f'{name}.json').read_text())
        models[name].pop('provenance')
    assert models['one'] == models['several']


def test_out_dir_files_are_byte_for_byte_each_recordings_own_extract(three_bags, tmp_path,
                                                                     capsys):
    # -j 1 and -j 2 write text formatted where each recording was extracted (a worker or this
    # process): the bytes are those of extracting that recording alone with --out.
    for jobs in (1, 2):
        _run(['extract', *three_bags, '--out-dir', tmp_path / f'j{jobs}', '-j', jobs], capsys)
    for bag in three_bags:
        alone = tmp_path / f'{Path(bag).name}.csv'
        _run(['extract', bag, '--out', alone], capsys)
        for jobs in (1, 2):
            assert (tmp_path / f'j{jobs}' / alone.name).read_bytes() == alone.read_bytes()


def test_out_dir_refuses_two_recordings_of_one_name(three_bags, tmp_path, capsys):
    other = bagkit.write_bag(tmp_path / 'x' / 'a', bagkit.scene(seconds=1.0))
    assert main(['extract', str(three_bags[0]), str(other), '--out-dir',
                 str(tmp_path / 'out')]) != 0
    err = capsys.readouterr().err
    assert 'would both be written to a.csv' in err, err
    assert not (tmp_path / 'out').exists()


def test_benchmark_with_workers_gives_every_number_but_the_timings_of_one_process():
    from fuzzy_yaw_ros.eval.benchmark import run_benchmark, TIMING_KEYS
    from synthetic import synthetic_inputs
    X, y = synthetic_inputs(300, seed=4)
    models = ('mamdani', 'sugeno', 'linear')

    def untimed(result):
        for split in result['splits']:
            for m in split['models'].values():
                for key in TIMING_KEYS + ('infer_runs',):
                    m.pop(key)
        return result['splits'], {m: {k: v for k, v in s.items() if k not in TIMING_KEYS}
                                  for m, s in result['summary'].items()}

    one, extras_one = run_benchmark(X, y, seed=3, splits=3, models=models, min_timing_s=0,
                                    jobs=1)
    two, extras_two = run_benchmark(X, y, seed=3, splits=3, models=models, min_timing_s=0,
                                    jobs=2)
    assert untimed(one) == untimed(two)
    for m in models:
        assert np.array_equal(extras_one['pred'][m], extras_two['pred'][m])


def test_transfer_takes_jobs_and_writes_the_same_results(tmp_path, capsys):
    from optional import need
    need('matplotlib')
    from test_camera_model import _camera_csv, _session, CAMERAS
    sessions = {name: _session(name) for name in CAMERAS}
    inputs = [_camera_csv(tmp_path / f'{n}.csv', sessions, [n]) for n in list(CAMERAS)[:2]]
    results = {}
    for jobs in (1, 2):
        out = tmp_path / f'j{jobs}'
        _run(['transfer', *inputs, '--out', out, '-j', jobs], capsys)
        results[jobs] = (out / 'results.json').read_bytes()
    assert results[1] == results[2]


def test_extract_workers_are_counted_from_the_command_line_alone(three_bags, tmp_path):
    from fuzzy_yaw_ros.parallel import default_jobs, extract_workers
    bags = [str(b) for b in three_bags]
    (tmp_path / 'out').mkdir()
    (tmp_path / 'out' / 'a.csv').write_text('x\n')     # an --out-dir is no recording
    assert extract_workers(['extract', *bags, '--out-dir', str(tmp_path / 'out'), '-j', '2']) == 1
    assert extract_workers(['extract', *bags, '--out', 'x.csv', '--jobs=3']) == 2
    assert extract_workers(['extract', *bags[:2], '-j3', '--out', 'x.csv']) == 1   # 2 recordings
    assert extract_workers(['extract', *bags, '--out', 'x.csv']) == min(default_jobs(), 3) - 1
    for argv in (['extract', *bags, '-j', '1'], ['extract', *bags, '-j0'],
                 ['extract', *bags, '-j'], ['extract', bags[0], str(tmp_path / 'out')],
                 ['fit', *bags, '-j', '2'], ['extract', *bags, '-j', '2', '--help']):
        assert extract_workers(argv) == 0, argv


def test_prestarted_workers_are_the_ones_run_tasks_uses(three_bags, monkeypatch):
    import os
    from fuzzy_yaw_ros import parallel
    monkeypatch.setattr(parallel, 'forking', lambda: False)    # where workers are spawned
    assert parallel.prestart(['extract', *map(str, three_bags), '-j', '2']) == 1
    pool = parallel._early[1]
    early = {p.pid for p in pool._processes.values()}
    out = run_tasks(_with_pid, [(k,) for k in range(4)], jobs=2, cost=[4, 3, 2, 1])
    assert not parallel._early                            # taken: not started twice
    workers = {pid for _, pid in out} - {os.getpid()}
    assert workers and workers <= early


def test_early_workers_nobody_took_are_stopped(three_bags, monkeypatch):
    from fuzzy_yaw_ros import parallel
    monkeypatch.setattr(parallel, 'forking', lambda: False)    # where workers are spawned
    parallel.prestart(['extract', *map(str, three_bags), '-j', '2'])
    processes = list(parallel._early[1]._processes.values())
    parallel.drop_early()
    assert not parallel._early and processes and not any(p.is_alive() for p in processes)
    parallel.prestart(['extract', *map(str, three_bags), '-j', '3'])   # 2 workers ...
    processes = list(parallel._early[2]._processes.values())
    assert run_tasks(_square, [(k,) for k in range(3)], jobs=2, cost=[1, 1, 1]) == [0, 1, 4]
    assert not parallel._early and not any(p.is_alive() for p in processes)  # ... not used


def test_the_command_starts_its_workers_early_and_writes_what_one_process_writes(three_bags,
                                                                                 tmp_path):
    import subprocess
    import sys
    bags = [str(b) for b in three_bags]

    def command(*args):
        return subprocess.run([sys.executable, '-m', 'fuzzy_yaw_ros', 'extract', *bags, *args],
                              capture_output=True, text=True, timeout=120)
    for jobs in ('1', '2'):
        done = command('--out-dir', str(tmp_path / f'j{jobs}'), '-j', jobs)
        assert done.returncode == 0, done.stderr
    for name in ('a.csv', 'b.csv', 'c.csv'):
        assert (tmp_path / 'j1' / name).read_bytes() == (tmp_path / 'j2' / name).read_bytes()
    # A command that fails before extracting stops the workers it started: it exits at once.
    done = command('--out-dir', str(tmp_path / 'j3'), '-j', '2', '--no-such-option')
    assert done.returncode == 2 and 'unrecognized arguments' in done.stderr
    assert not (tmp_path / 'j3').exists()


def _warmed(k):
    """(pid, whether this process has the typestore built, SIGTERM's handler is the default)."""
    import os
    import signal
    from fuzzy_yaw_ros.data.typestore import default_typestore
    return (os.getpid(), default_typestore.cache_info().currsize,
            signal.getsignal(signal.SIGTERM) is signal.SIG_DFL)


def _warm_run(forking):
    """Run _warmed's tasks with -j 2 and a warm-up in a fresh process; its workers' answers."""
    import subprocess
    import sys
    code = (f'import os, signal, sys\nsys.path.insert(0, {str(Path(__file__).parent)!r})\n'
            'from fuzzy_yaw_ros import parallel\n'
            'from fuzzy_yaw_ros.data.typestore import default_typestore\n'
            'import test_jobs\n'
            'signal.signal(signal.SIGTERM, lambda *a: None)   # as the command installs one\n'
            f'parallel.forking = (lambda: False) if {not forking} else parallel.forking\n'
            'out = parallel.run_tasks(test_jobs._warmed, [(k,) for k in range(6)], jobs=2,\n'
            '                         cost=[6, 5, 4, 3, 2, 1], warm=default_typestore)\n'
            'print(sorted({(s, d) for pid, s, d in out if pid != os.getpid()}))\n')
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


def test_a_forked_worker_starts_with_what_this_process_built():
    """Workers forked after the warm-up have its typestore (no imports, no build of their own)."""
    assert _warm_run(forking=True) == '[(1, True)]'     # and SIGTERM ends them, as spawned
    assert _warm_run(forking=False) == '[(0, True)]'    # spawned: nothing built in them
