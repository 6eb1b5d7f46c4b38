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
              jobs: int | None = None) -> list:
    """
    Return [fn(*task) for task in tasks], in up to `jobs` worker processes (None: the cores).

    fn must be a module-level function and the tasks and results picklable.
    The exception of the first task (in the order given) that failed is raised,
    as -j 1 would raise it.
    """
    return list(iter_tasks(fn, tasks, jobs))


def iter_tasks(fn: Callable[..., Any], tasks: Iterable[Sequence[Any]],
               jobs: int | None = None) -> Iterator:
    """Yield run_tasks' results one by one, in order, as soon as each is there."""
    tasks = list(tasks)
    jobs = min(default_jobs() if jobs is None else jobs, len(tasks))
    if jobs <= 1:
        for task in tasks:
            yield fn(*task)
        return
    pool = concurrent.futures.ProcessPoolExecutor(
        jobs, mp_context=multiprocessing.get_context('spawn'), initializer=_worker_start)
    futures = [pool.submit(fn, *task) for task in tasks]
    try:
        for f in futures:
            yield f.result()
    except BaseException:  # a failed task, Ctrl-C or a consumer that stopped: end the others
        _stop(pool, futures)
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
