"""The generator's background producer: order, errors, and a thread that is over when it ends."""

import dataclasses
import time
import types

import pytest

from graspxl_jax.generate.producer import Producer


def _layout(batches: dict[int, list[int]]):
    return types.SimpleNamespace(
        sources=[f"obj{i}" for i in range(1 + max(i for s in batches.values() for i in s))],
        batch_sources=lambda b: batches[b],
    )


def _prepare(sources):
    try:
        for position, source in enumerate(sources):
            yield position, f"prepared {source}"
    finally:  # closed when the thread's last frame is freed (as the workers of `run_prepare`)
        time.sleep(0.3)


@dataclasses.dataclass
class _Inputs:
    """A stand-in for `BatchInputs` (the producer only replaces its ``seconds``)."""

    batch: int
    results: dict
    seconds: float = 0.0


def _build(batch, results):
    return _Inputs(batch, results)


def test_batches_come_in_order_and_the_thread_is_over_at_the_end():
    producer = Producer(_layout({0: [0, 1], 1: [1, 2], 2: [3]}), [0, 1, 2], _prepare, _build)
    got = [(x.batch, sorted(x.results)) for x in producer]
    assert got == [(0, [0, 1]), (1, [1, 2]), (2, [3])]
    assert producer.objects_done == 4  # object 1 prepared once for two batches
    # Joined before the iteration returns: a thread still freeing its last frame's jax arrays
    # while the interpreter shuts down aborts the process (seen in `generate` with 4 devices).
    assert not producer._thread.is_alive()


def test_an_error_in_the_thread_is_raised_in_the_consumer():
    def build(batch, results):
        if batch == 1:
            raise ValueError("bad batch")
        return _build(batch, results)

    producer = Producer(_layout({0: [0], 1: [1]}), [0, 1], _prepare, build)
    it = iter(producer)
    assert next(it).batch == 0
    with pytest.raises(ValueError, match="bad batch"):
        next(it)
    assert not producer._thread.is_alive()
