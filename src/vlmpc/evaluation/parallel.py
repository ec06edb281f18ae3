"""Parallel execution of `vlmpc.evaluation.runner`'s jobs: a local process pool or Ray.

Both run ``runner(spec, config.vlm_concurrency)`` for every spec in worker processes (each with
``config.threads`` torch threads) and hand each summary, or the error that ended the episode, to
``finish`` in the driver, which writes the episode files. An interrupted driver (Ctrl-C, or the
SIGTERM that `vlmpc.interrupts.stop_on_sigterm` turns into one) stops its pool's workers before
it ends, so no episode keeps running after its run (a rerun repeats the unfinished ones).
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from vlmpc.evaluation.runner import EvalConfig, Job, JobSpec, RunLog


def init_worker(threads: int) -> None:
    import torch

    torch.set_num_threads(threads)


def run_pool(
    specs: list[JobSpec],
    config: EvalConfig,
    runner: Callable[[JobSpec, int], dict[str, Any]],
    finish: Callable[[Job, dict[str, Any] | None, str | None], None],
    log: RunLog,
) -> None:
    context = multiprocessing.get_context("spawn")  # no forked GL contexts or torch threads
    before = set(multiprocessing.active_children())
    pool = ProcessPoolExecutor(
        config.workers, mp_context=context, initializer=init_worker, initargs=(config.threads,)
    )
    try:
        running: dict[Future[dict[str, Any]], Job] = {}
        queue = list(specs)
        while queue or running:
            while queue and len(running) < config.workers:
                spec = queue.pop(0)
                log.write("episode_start", job=spec.job.name)
                running[pool.submit(runner, spec, config.vlm_concurrency)] = spec.job
            finished, _ = wait(list(running), return_when=FIRST_COMPLETED)
            for future in finished:
                job = running.pop(future)
                err = future.exception()
                if err is not None:
                    finish(job, None, f"{type(err).__name__}: {err}")
                else:
                    finish(job, future.result(), None)
    except BaseException:
        # shutdown() would wait for the running episodes; a worker of a stopped run must not
        # go on for minutes (or forever, waiting on a queue whose driver is gone)
        pool.shutdown(wait=False, cancel_futures=True)
        workers = [p for p in multiprocessing.active_children() if p not in before]
        for worker in workers:
            worker.terminate()
        for worker in workers:
            worker.join(timeout=10)
        raise
    pool.shutdown()


def run_ray(
    specs: list[JobSpec],
    config: EvalConfig,
    runner: Callable[[JobSpec, int], dict[str, Any]],
    finish: Callable[[Job, dict[str, Any] | None, str | None], None],
    log: RunLog,
) -> None:
    try:
        import ray
    except ImportError as err:
        raise ImportError(
            "--ray-address needs Ray, an optional extra: pip install 'vlmpc[ray]'"
        ) from err
    started = not ray.is_initialized()
    if started:
        if config.ray_address == "local":
            # address="local": a new instance even when another Ray cluster runs on this
            # machine (a bare init would join that one, and refuses num_cpus there)
            ray.init(address="local", num_cpus=config.workers)
        else:
            ray.init(address=config.ray_address)
    try:
        drain_ray(ray, specs, config, runner, finish, log)
    finally:
        if started:
            ray.shutdown()


def drain_ray(
    ray: Any,
    specs: list[JobSpec],
    config: EvalConfig,
    runner: Callable[[JobSpec, int], dict[str, Any]],
    finish: Callable[[Job, dict[str, Any] | None, str | None], None],
    log: RunLog,
) -> None:
    def remote_job(spec: JobSpec, slots: int) -> dict[str, Any]:
        init_worker(config.threads)
        return runner(spec, slots)

    task = ray.remote(num_cpus=config.threads)(remote_job)
    refs = {}
    for spec in specs:
        log.write("episode_start", job=spec.job.name)
        refs[task.remote(spec, config.vlm_concurrency)] = spec.job
    while refs:
        ready, _ = ray.wait(list(refs), num_returns=1)
        for ref in ready:
            job = refs.pop(ref)
            try:
                summary = ray.get(ref)
            except Exception as err:
                finish(job, None, f"{type(err).__name__}: {err}")
            else:
                finish(job, summary, None)
