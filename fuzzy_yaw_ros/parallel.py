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
-j N: independent tasks (one recording, one benchmark split) in worker processes.

Results come back in task order, so every output is what -j 1 gives; workers ignore Ctrl-C.
A caller with a warm-up (extract: its typestore) has its workers forked from this process after
it where that is safe (Linux, no other thread): they start with its imports and caches; else
they are spawned (docs/performance.md, many recordings).
"""

import collections
from collections.abc import Callable, Iterable, Iterator, Sequence
import concurrent.futures
import importlib
import multiprocessing
import os
from pathlib import Path
import signal
import sys
import threading
from typing import Any

from .allocator import keep_chunk_buffers
from .errors import WorkerLostError

# How often a wait for a task's result asks whether whoever holds the task is still there.
LOST_CHECK_S = 0.5


def default_jobs() -> int:
    """Return the cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def run_tasks(fn: Callable[..., Any], tasks: Iterable[Sequence[Any]],
              jobs: int | None = None, cost: Sequence[float] | None = None,
              warm: Callable[[], Any] | None = None) -> list:
    """
    Return [fn(*task) for task in tasks], in up to `jobs` worker processes (None: the cores).

    fn must be a module-level function and the tasks and results picklable.
    The exception of the first task (in the order given) that failed is raised,
    as -j 1 would raise it. cost (one number per task, e.g. a recording's bytes):
    this process runs tasks too, beside jobs - 1 workers, and the costliest start
    first (see iter_tasks). warm: run here before the workers start, which are
    then forked from this process where that is safe (forking()).
    """
    return list(iter_tasks(fn, tasks, jobs, cost, warm))


def iter_tasks(fn: Callable[..., Any], tasks: Iterable[Sequence[Any]],
               jobs: int | None = None, cost: Sequence[float] | None = None,
               warm: Callable[[], Any] | None = None) -> Iterator:
    """
    Yield run_tasks' results one by one, in order, as soon as each is there.

    With cost, this process takes tasks too while its jobs - 1 workers start (a
    worker's start and imports are then off the critical path: one fewer to wait
    for) and tasks start costliest first, so that the last to finish is a small one.
    With warm, forked workers start with what warm built and this process imported.
    """
    tasks = list(tasks)
    jobs = min(default_jobs() if jobs is None else jobs, len(tasks))
    if jobs <= 1:
        for task in tasks:
            yield fn(*task)
        return
    fork = warm is not None and forking()
    if warm is not None:
        warm()
    if cost is not None:
        yield from _shared(fn, tasks, jobs, cost, fork)
        return
    pool = _pool(jobs, fork)
    futures = [pool.submit(fn, *task) for task in tasks]
    try:
        for i, f in enumerate(futures):
            yield _result(f, tasks, i)
    except BaseException:  # a failed task, Ctrl-C or a consumer that stopped: end the others
        _stop(pool, futures)
        raise
    pool.shutdown()


# Workers started before this process's own imports (prestart), by their number.
_early: dict[int, concurrent.futures.ProcessPoolExecutor] = {}
# What an early worker imports while this process imports its own: an extract task's modules.
EARLY_IMPORTS = ('fuzzy_yaw_ros.data.jobs',)
RECORDING_SUFFIXES = ('.mcap', '.db3')


def prestart(argv: Sequence[str]) -> int:
    """
    Start `fuzzy-yaw extract`'s -j workers now, before this process imports the command.

    argv: the command line after `fuzzy-yaw`. A worker's start and imports then run
    beside this process's own instead of after them (docs/performance.md, many
    recordings); the first pool of that size run_tasks makes is this one. Returns the
    workers started (0: not an extract of several recordings with -j above 1, or workers
    that will be forked from this process once it has imported the command: forking()).
    """
    workers = extract_workers(argv)
    if workers and not forking():   # (forked after the imports instead: nothing to start)
        pool = _new_pool(workers)
        for _ in range(workers):
            pool.submit(_import_early)
        _early[workers] = pool
    return workers


def drop_early() -> None:
    """Stop early workers no run_tasks took (the command failed first, or counted otherwise)."""
    while _early:
        _stop(_early.popitem()[1], [])


def extract_workers(argv: Sequence[str]) -> int:
    """
    Return the workers `fuzzy-yaw extract` will start for argv, from argv alone (0: none).

    The recordings are the arguments that name a recording (an .mcap or .db3 file, or a
    directory holding metadata.yaml or one); -j N / --jobs N as the parser reads them,
    default the cores. A miscount costs only the early start: run_tasks makes its own.
    """
    if not argv or argv[0] != 'extract' or '-h' in argv or '--help' in argv:
        return 0
    jobs, recordings, words = None, 0, iter(argv[1:])
    for word in words:
        if word in ('-j', '--jobs'):
            word = '--jobs=' + next(words, '')
        if word.startswith('--jobs=') or (word.startswith('-j') and word[2:].isdigit()):
            value = word[7:] if word.startswith('--jobs=') else word[2:]
            jobs = int(value) if value.isdigit() else 1
        elif not word.startswith('-') and _is_recording(Path(word)):
            recordings += 1
    jobs = default_jobs() if jobs is None else jobs
    return max(min(jobs, recordings) - 1, 0) if recordings >= 2 else 0


def _is_recording(path):
    try:
        if path.is_dir():
            return (path / 'metadata.yaml').is_file() or any(
                f.suffix in RECORDING_SUFFIXES for f in path.iterdir())
        return path.suffix in RECORDING_SUFFIXES and path.is_file()
    except OSError:
        return False


def _import_early():
    for name in EARLY_IMPORTS:
        importlib.import_module(name)
    return os.getpid()


def forking() -> bool:
    """
    Whether workers may be forked from this process: Linux, and no thread but this one.

    A forked worker starts with this process's imports and caches (no interpreter start,
    no imports: ~0.6 s of CPU for extract's); a thread holding a lock when the fork is
    made would leave the lock held in the worker, so then (and elsewhere) they are spawned.
    """
    return (sys.platform.startswith('linux') and threading.active_count() == 1
            and 'fork' in multiprocessing.get_all_start_methods())


def _pool(workers, fork=False):
    """Return the early pool of `workers` (prestart), a new one, or one forked from here."""
    pool = None if fork else _early.pop(workers, None)
    drop_early()
    return pool or _new_pool(workers, fork)


def _new_pool(workers, fork=False):
    if fork:    # what is buffered here would be written again by each worker's exit
        sys.stdout.flush()
        sys.stderr.flush()
    return concurrent.futures.ProcessPoolExecutor(
        workers, mp_context=multiprocessing.get_context('fork' if fork else 'spawn'),
        initializer=_worker_start)


def _shared(fn, tasks, jobs, cost, fork=False):
    """
    Yield [fn(*task)] in order; this process and jobs - 1 workers take them, costliest first.

    Each worker holds one task at a time: a thread here hands it the next as soon as its
    last is done, and this process takes the next whenever it is free itself. A task is
    never queued behind a busy worker while this process idles (docs/performance.md); one
    whose worker process or feeding thread is gone is a WorkerLostError, not a wait.
    """
    queue = collections.deque(sorted(range(len(tasks)), key=lambda i: -cost[i]))
    pool = _pool(jobs - 1, fork)
    state = threading.Condition()
    done, holder = {}, {}  # task index -> its finished Future; -> the thread that took it
    running, stopped = [], []  # the Futures in the workers; set once the tasks end early

    def take(thread=None):
        with state:
            if not queue or stopped:
                return None
            i = queue.popleft()
            holder[i] = thread or threading.current_thread()
            return i

    def submit(i):
        future = pool.submit(fn, *tasks[i])
        with state:
            running.append(future)
        return future

    def feed(i, future):  # a thread per worker: its results in, its next task out
        while True:
            concurrent.futures.wait([future])
            with state:
                done[i] = future
                running.remove(future)
                state.notify_all()
            i = take()
            if i is None:
                return
            try:
                future = submit(i)
            except Exception as exc:  # the pool was ended (a failure, Ctrl-C)
                future = concurrent.futures.Future()
                future.set_exception(exc)

    def lost(i):  # under state: task i taken by a thread that has ended without it
        return i not in done and not holder[i].is_alive()

    _start_feeders(jobs - 1, take, submit, feed)
    nxt = 0
    try:
        while nxt < len(tasks):
            i = take()
            if i is not None:
                future = concurrent.futures.Future()
                try:
                    future.set_result(fn(*tasks[i]))
                except Exception as exc:  # raised in task order, as -j 1 would
                    future.set_exception(exc)
                with state:
                    done[i] = future
            with state:
                while i is None and nxt not in done:
                    state.wait_for(lambda: nxt in done or lost(nxt), LOST_CHECK_S)
                    if lost(nxt):
                        raise WorkerLostError(f'-j: {_task_name(tasks, nxt)}: the thread '
                                              'feeding its worker ended without its result')
                ready = []
                while nxt in done:
                    ready.append(done.pop(nxt))
                    nxt += 1
            for k, future in enumerate(ready, nxt - len(ready)):
                yield _result(future, tasks, k)
    except BaseException:  # a failed task, Ctrl-C or a consumer that stopped: end the others
        with state:
            stopped.append(True)
            futures = list(running)
        _stop(pool, futures)
        raise
    pool.shutdown()


def _start_feeders(n, take, submit, feed):
    """Start a feeding thread per worker, each with the costliest task left, taken for it."""
    for _ in range(n):
        first = []  # the feeder's arguments: its first task and that task's Future
        feeder = threading.Thread(target=lambda args=first: feed(*args), daemon=True)
        i = take(feeder)
        if i is None:
            return
        first += [i, submit(i)]
        feeder.start()


def _result(future, tasks, i):
    """Return a finished task's result; a worker process that died is a WorkerLostError."""
    try:
        return future.result()
    except concurrent.futures.BrokenExecutor:
        raise WorkerLostError(f'-j: {_task_name(tasks, i)}: its worker process ended without '
                              'its result (killed? out of memory?)') from None


def _task_name(tasks, i):
    """Name task i: its recording or file where its first argument is a path."""
    first = tasks[i][0] if tasks[i] else None
    if isinstance(first, (str, os.PathLike)):
        return str(first)
    return f'task {i + 1} of {len(tasks)}'


def _worker_start():
    """In a worker: Ctrl-C is the parent's to handle; SIGTERM (the parent's stop) ends it."""
    keep_chunk_buffers()  # as the fuzzy-yaw process itself (entry.py)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)   # forked: not the command's own handler
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})


def _stop(pool, futures):
    for f in futures:
        f.cancel()
    for process in list((getattr(pool, '_processes', None) or {}).values()):
        process.terminate()
    pool.shutdown(wait=True, cancel_futures=True)
