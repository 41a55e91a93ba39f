"""Run `prepare_entry` over many sources: inline, on a local process pool, or as Ray tasks."""

from __future__ import annotations

import multiprocessing
import os
import pathlib
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

from graspxl_jax.objects.config import ObjectConfig
from graspxl_jax.objects.prepare import PrepareResult, prepare_entry

LOCAL_RAY = "local"
"""``ray_address`` value that starts a private local Ray for the run."""


def _task(source: str, config: ObjectConfig, graspable, cache_dir, use_cache) -> PrepareResult:
    return prepare_entry(
        source, config, graspable=graspable, cache_dir=cache_dir, use_cache=use_cache
    )


def run_prepare(
    sources: list[str],
    config: ObjectConfig,
    *,
    graspable=None,
    cache_dir: str | pathlib.Path | None = None,
    use_cache: bool = True,
    jobs: int = 1,
    ray_address: str | None = None,
) -> Iterator[tuple[int, PrepareResult]]:
    """Prepare every source; yield ``(index in sources, result)`` as results arrive.

    Args:
      sources: inputs (see `expand_sources`).
      config: pipeline parameters.
      graspable: selector applied to every input, or None.
      cache_dir: cache root, or None for the default.
      use_cache: read and write the cache.
      jobs: worker processes (local pool) or CPUs of a local Ray; 1 without Ray runs inline.
      ray_address: None for no Ray; `LOCAL_RAY` to start a local Ray; else a cluster address
        (whose workers must have graspxl_jax installed).
    """
    args = (config, graspable, cache_dir, use_cache)
    if ray_address is not None:
        yield from _run_ray(sources, args, jobs, ray_address)
    elif jobs <= 1:
        for i, src in enumerate(sources):
            yield i, _task(src, *args)
    else:
        yield from _run_pool(sources, args, jobs)


def _run_pool(sources, args, jobs) -> Iterator[tuple[int, PrepareResult]]:
    # spawn: the caller may hold threads (JAX, tqdm) that make fork unsafe. One OpenMP thread
    # per worker (coacd uses OpenMP), as Ray does for its tasks, unless the caller chose.
    context = multiprocessing.get_context("spawn")
    omp = os.environ.get("OMP_NUM_THREADS")
    os.environ["OMP_NUM_THREADS"] = omp or "1"
    try:
        yield from _pool_loop(sources, args, jobs, context)
    finally:
        if omp is None:
            del os.environ["OMP_NUM_THREADS"]


def _pool_loop(sources, args, jobs, context) -> Iterator[tuple[int, PrepareResult]]:
    with ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool:
        pending, todo = {}, iter(enumerate(sources))
        while True:
            while len(pending) < 4 * jobs and (item := next(todo, None)) is not None:
                pending[pool.submit(_task, item[1], *args)] = item[0]
            if not pending:
                return
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                yield pending.pop(future), future.result()


def _run_ray(sources, args, jobs, address) -> Iterator[tuple[int, PrepareResult]]:
    import ray  # the `dist` extra

    started = not ray.is_initialized()
    if started:
        if address == LOCAL_RAY:
            ray.init(num_cpus=max(jobs, 1), include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=address, log_to_driver=False)
    try:
        task = ray.remote(num_cpus=1)(_task)
        shared = [ray.put(a) for a in args]
        in_flight = 4 * max(int(ray.available_resources().get("CPU", jobs)), 1)
        pending, todo = {}, iter(enumerate(sources))
        while True:
            while len(pending) < in_flight and (item := next(todo, None)) is not None:
                pending[task.remote(item[1], *shared)] = item[0]
            if not pending:
                return
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                yield pending.pop(ref), ray.get(ref)
    finally:
        if started:
            ray.shutdown()
