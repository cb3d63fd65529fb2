"""Where sweep episodes run: in this process, on a local process pool, or as Ray tasks.

Each backend takes the pending tasks and yields one row per task, in completion order. A worker
that dies (segfault, OOM kill) costs only the episode it was running: that row is recorded as
failed and the sweep goes on.
"""

from __future__ import annotations

import multiprocessing
import os
import socket
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Iterator

from twin.errors import UserError
from twin.sweep import failed_row, run_task

Task = tuple[str, int, int, float]


def serial(tasks: list[Task], **_) -> Iterator[dict]:
    for task in tasks:
        yield run_task(task)


#: One BLAS / OpenMP thread per worker: the pool is the parallelism, and a worker's numpy, scipy
#: or torch spinning threads on the other workers' cores only costs (a user's setting wins).
SINGLE_THREAD = {k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}


def _pool(workers: int) -> ProcessPoolExecutor:
    for key, value in SINGLE_THREAD.items():  # spawned children inherit the environment
        os.environ.setdefault(key, value)
    # spawn: the same start on Linux and macOS, and no forked copy of torch / EGL state
    return ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"))


def local(tasks: list[Task], workers: int | None = None, **_) -> Iterator[dict]:
    """A process pool over ``workers`` cores (default: all). At most two tasks per worker are
    in flight, so when the pool breaks the suspects are few; each suspect is then re-run alone
    in a fresh pool, and the one that kills it again is the failed row."""
    workers = workers or os.cpu_count() or 1
    queue = list(reversed(tasks))
    suspects: list[Task] = []
    pool = _pool(workers)
    in_flight: dict = {}
    try:
        while queue or in_flight or suspects:
            if suspects and not in_flight:
                pool.shutdown(wait=True, cancel_futures=True)
                while suspects:
                    task = suspects.pop()
                    alone = _pool(1)
                    try:
                        yield alone.submit(run_task, task).result()
                    except BrokenProcessPool:
                        yield failed_row(task, "WorkerCrashed: the worker process died running "
                                               "this episode, alone in its pool")
                    finally:
                        alone.shutdown(wait=True)
                pool = _pool(workers)
                continue
            while queue and len(in_flight) < 2 * workers and not suspects:
                task = queue.pop()
                in_flight[pool.submit(run_task, task)] = task
            if not in_flight:
                continue
            done, _ = wait(in_flight, return_when=FIRST_COMPLETED)
            for fut in done:
                task = in_flight.pop(fut)
                try:
                    yield fut.result()
                except BrokenProcessPool:
                    suspects.append(task)
            if suspects:  # the pool is dead: everything still in flight is a suspect too
                suspects.extend(in_flight.values())
                in_flight.clear()
    finally:
        pool.shutdown(wait=False, cancel_futures=True)


# --- Ray --------------------------------------------------------------------------------------

#: Seconds to wait for a Ray head before calling an --address unreachable.
CONNECT_TIMEOUT = 5.0


def check_address(address: str, timeout: float = CONNECT_TIMEOUT) -> None:
    """Fail in seconds, with a clear message, when nothing listens at host:port."""
    if address in ("auto", "local"):
        return
    hostport = address.split("://", 1)[-1]
    host, sep, port = hostport.rpartition(":")
    if not sep or not port.isdigit():
        raise UserError(f"--address '{address}': expected HOST:PORT (the Ray head's GCS port, "
                        "6379 by default) or ray://HOST:10001")
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as exc:
        reason = "timed out" if isinstance(exc, TimeoutError) else exc.strerror or str(exc)
        raise UserError(f"--address {address}: no Ray head answers ({reason} after "
                        f"{timeout:g} s); start one with `ray start --head` or fix HOST:PORT")


def ray_tasks(tasks: list[Task], workers: int | None = None, address: str | None = None,
              **_) -> Iterator[dict]:
    """The same episodes as Ray tasks. Ray reuses its worker processes, so the per-process
    twin of :func:`twin.sweep.run_task` is built once per worker here too. ``address=None``
    starts a local Ray with ``workers`` CPUs; otherwise it joins that cluster."""
    try:
        import ray
    except ImportError:
        raise UserError("--backend ray: ray is not installed; pip install 'cranetwin[ray]'") from None
    if address is not None:
        check_address(address)
    started_here = not ray.is_initialized()
    if started_here:
        kwargs = dict(include_dashboard=False, log_to_driver=False, configure_logging=False,
                      runtime_env={"env_vars": SINGLE_THREAD})
        try:
            if address is None:
                ray.init(num_cpus=workers or os.cpu_count(), **kwargs)
            else:
                ray.init(address=address, **kwargs)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise UserError(f"--address {address}: Ray would not start or connect ({first})") from None
    remote = ray.remote(num_cpus=1, max_retries=0)(run_task)
    limit = 2 * int(ray.cluster_resources().get("CPU", 1))
    queue = list(reversed(tasks))
    in_flight: dict = {}
    try:
        while queue or in_flight:
            while queue and len(in_flight) < limit:
                task = queue.pop()
                in_flight[remote.remote(task)] = task
            ready, _ = ray.wait(list(in_flight), num_returns=1)
            for ref in ready:
                task = in_flight.pop(ref)
                try:
                    yield ray.get(ref)
                except (ray.exceptions.WorkerCrashedError, ray.exceptions.RayTaskError) as exc:
                    yield failed_row(task, f"{type(exc).__name__}: {str(exc).splitlines()[0]}"[:300])
    finally:
        for ref in in_flight:
            ray.cancel(ref, force=True)
        if started_here:
            ray.shutdown()


BACKENDS = {"serial": serial, "local": local, "ray": ray_tasks}
