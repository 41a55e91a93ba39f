"""Objects prepared and batches built on a background thread, one batch ahead of the device.

The objects pipeline (`graspxl_jax.objects.run_prepare`: inline, a local process pool or Ray)
runs over the sources of this process's pending batches, in order; the thread collects its
results, builds each batch's inputs (`build_batch`: MuJoCo models, rest poses, objectives) and
hands them over through a queue of size ``ahead``, so host work overlaps the device's.
"""

from __future__ import annotations

import dataclasses
import queue
import threading
import time
from collections.abc import Callable, Iterator, Sequence

from graspxl_jax.generate.batch import BatchInputs
from graspxl_jax.generate.layout import ShardLayout
from graspxl_jax.objects import PrepareResult


class Producer:
    """Iterate over `BatchInputs` of ``batches`` (in order), made on a background thread.

    Args:
      layout: the dataset layout.
      batches: the batch numbers to make, in order.
      prepare: ``sources -> iterator of (position, PrepareResult)`` (e.g. `run_prepare` with
        its settings bound).
      build: ``(batch, {source index: PrepareResult}) -> BatchInputs``.
      ahead: batches built in advance.

    Attributes:
      objects_done: sources prepared so far (for the progress bar).
    """

    def __init__(
        self,
        layout: ShardLayout,
        batches: Sequence[int],
        prepare: Callable[[list[str]], Iterator[tuple[int, PrepareResult]]],
        build: Callable[[int, dict[int, PrepareResult]], BatchInputs],
        ahead: int = 1,
    ):
        self.layout, self.batches = layout, list(batches)
        self._prepare, self._build = prepare, build
        self._queue: queue.Queue = queue.Queue(maxsize=max(ahead, 1))
        self.objects_done = 0
        self.started = time.perf_counter()
        self._thread = threading.Thread(target=self._work, name="generate-producer", daemon=True)
        self._thread.start()

    def _work(self):
        try:
            needed = []  # source indices in order of first use, and the last batch using each
            last_use: dict[int, int] = {}
            for b in self.batches:
                for i in self.layout.batch_sources(b):
                    if i not in last_use:
                        needed.append(i)
                    last_use[i] = b
            results: dict[int, PrepareResult] = {}
            stream = iter(self._prepare([self.layout.sources[i] for i in needed]))
            for b in self.batches:
                want = self.layout.batch_sources(b)
                while any(i not in results for i in want):
                    position, result = next(stream)
                    results[needed[position]] = result
                    self.objects_done += 1
                start = time.perf_counter()
                inputs = self._build(b, {i: results[i] for i in want})
                inputs = _with_seconds(inputs, time.perf_counter() - start)
                for i in want:
                    if last_use[i] == b:
                        results.pop(i)
                self._queue.put(("ok", inputs))
            self._queue.put(("end", None))
        except BaseException as e:  # handed to the consumer, raised there
            self._queue.put(("error", e))

    def __iter__(self) -> Iterator[BatchInputs]:
        while True:
            kind, item = self._queue.get()
            if kind != "ok":
                # The thread's last frame still holds jax arrays: let it free them now, not
                # while the interpreter shuts down (jaxlib aborts the process if an array's
                # storage is freed on a thread that finalization is stopping).
                self._thread.join()
            if kind == "end":
                return
            if kind == "error":
                raise item
            yield item


def _with_seconds(inputs: BatchInputs, seconds: float) -> BatchInputs:

    return dataclasses.replace(inputs, seconds=seconds)
