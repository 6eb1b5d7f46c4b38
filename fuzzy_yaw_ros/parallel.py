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

Results come back in task order, so every output is what -j 1 gives; workers are spawned and
ignore Ctrl-C (docs/performance.md, many recordings).
"""

import collections
from collections.abc import Callable, Iterable, Iterator, Sequence
import concurrent.futures
import multiprocessing
import os
import signal
from typing import Any

from .allocator import keep_chunk_buffers


def default_jobs() -> int:
    """Return the cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def run_tasks(fn: Callable[..., Any], tasks: Iterable[Sequence[Any]],
              jobs: int | None = None, cost: Sequence[float] | None = None) -> list:
    """
    Return [fn(*task) for task in tasks], in up to `jobs` worker processes (None: the cores).

    fn must be a module-level function and the tasks and results picklable.
    The exception of the first task (in the order given) that failed is raised,
    as -j 1 would raise it. cost (one number per task, e.g. a recording's bytes):
    this process runs tasks too, beside jobs - 1 workers, and the costliest start
    first (see iter_tasks).
    """
    return list(iter_tasks(fn, tasks, jobs, cost))


def iter_tasks(fn: Callable[..., Any], tasks: Iterable[Sequence[Any]],
               jobs: int | None = None, cost: Sequence[float] | None = None) -> Iterator:
    """
    Yield run_tasks' results one by one, in order, as soon as each is there.

    With cost, this process takes tasks too while its jobs - 1 workers start (a
    worker's start and imports are then off the critical path: one fewer to wait
    for) and tasks start costliest first, so that the last to finish is a small one.
    """
    tasks = list(tasks)
    jobs = min(default_jobs() if jobs is None else jobs, len(tasks))
    if jobs <= 1:
        for task in tasks:
            yield fn(*task)
        return
    if cost is not None:
        yield from _shared(fn, tasks, jobs, cost)
        return
    pool = _pool(jobs)
    futures = [pool.submit(fn, *task) for task in tasks]
    try:
        for f in futures:
            yield f.result()
    except BaseException:  # a failed task, Ctrl-C or a consumer that stopped: end the others
        _stop(pool, futures)
        raise
    pool.shutdown()


def _pool(workers):
    return concurrent.futures.ProcessPoolExecutor(
        workers, mp_context=multiprocessing.get_context('spawn'), initializer=_worker_start)


def _shared(fn, tasks, jobs, cost):
    """Yield [fn(*task)] in order; this process and jobs - 1 workers take them, costliest first."""
    queue = collections.deque(sorted(range(len(tasks)), key=lambda i: -cost[i]))
    pool = _pool(jobs - 1)
    running, done = {}, {}  # task index -> its Future: in a worker, or finished
    nxt = 0
    try:
        while nxt < len(tasks):
            # Every worker holds a task and one queued behind it, so none idles while this
            # process is busy with its own; this process takes the next one after those.
            while queue and len(running) < 2 * (jobs - 1):
                i = queue.popleft()
                running[i] = pool.submit(fn, *tasks[i])
            if queue:
                i = queue.popleft()
                done[i] = concurrent.futures.Future()
                try:
                    done[i].set_result(fn(*tasks[i]))
                except Exception as exc:  # raised in task order, as -j 1 would
                    done[i].set_exception(exc)
            elif nxt not in done:
                concurrent.futures.wait(running.values(),
                                        return_when=concurrent.futures.FIRST_COMPLETED)
            for i in [i for i, f in running.items() if f.done()]:
                done[i] = running.pop(i)
            while nxt in done:
                yield done.pop(nxt).result()
                nxt += 1
    except BaseException:  # a failed task, Ctrl-C or a consumer that stopped: end the others
        _stop(pool, list(running.values()))
        raise
    pool.shutdown()


def _worker_start():
    """In a worker: Ctrl-C is the parent's to handle; SIGTERM (the parent's stop) is not held."""
    keep_chunk_buffers()  # as the fuzzy-yaw process itself (entry.py)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})


def _stop(pool, futures):
    for f in futures:
        f.cancel()
    for process in list((getattr(pool, '_processes', None) or {}).values()):
        process.terminate()
    pool.shutdown(wait=True, cancel_futures=True)
