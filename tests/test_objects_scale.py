"""Scale policies and the paper's size filter (pure NumPy, no coacd)."""

import numpy as np
import pytest

from graspxl_jax.objects import FilteredError, ObjectConfig, ObjectError
from graspxl_jax.objects.config import SCALE_CLASSES
from graspxl_jax.objects.scale import check_filter, check_plausible, scale_factor

EXT = np.array([0.5, 1.0, 2.0])  # source units


def test_keep_and_factor():
    assert scale_factor(EXT, ObjectConfig(), "ab" * 32) == (1.0, "")
    assert scale_factor(EXT, ObjectConfig(scale="0.001"), "ab" * 32) == (0.001, "")


@pytest.mark.parametrize("size_class", sorted(SCALE_CLASSES))
def test_objaverse_class_sets_min_dimension(size_class):
    lo, hi = SCALE_CLASSES[size_class]
    widths = []
    for digest in ("0" * 64, "f" * 64, "1234abcd" * 8):
        factor, got = scale_factor(EXT, ObjectConfig(scale=f"objaverse:{size_class}"), digest)
        assert got == size_class
        widths.append(EXT.min() * factor)
    assert all(lo <= w <= hi for w in widths) and len(set(widths)) == 3


def test_objaverse_draws_class_deterministically():
    config = ObjectConfig(scale="objaverse")
    draws = [scale_factor(EXT, config, f"{i:064x}") for i in range(30)]
    assert {c for _, c in draws} == set(SCALE_CLASSES)
    assert draws == [scale_factor(EXT, config, f"{i:064x}") for i in range(30)]


def test_bad_scale_policy():
    with pytest.raises(ValueError, match="scale must be"):
        ObjectConfig(scale="huge")
    with pytest.raises(ValueError):
        ObjectConfig(scale="-2")


@pytest.mark.parametrize(
    "extents, volume, code",
    [
        ((0.005, 0.05, 0.05), 1e-5, "too_thin"),
        ((0.12, 0.15, 0.2), 1e-3, "too_thick"),
        ((0.02, 0.05, 0.35), 1e-4, "too_long"),
        ((0.02, 0.02, 0.02), 5e-6, "too_small"),
    ],
)
def test_filter_reasons(extents, volume, code):
    with pytest.raises(FilteredError) as err:
        check_filter(np.array(extents), volume, ObjectConfig())
    assert err.value.code == code and "cm" in str(err.value)
    check_filter(np.array(extents), volume, ObjectConfig(apply_filter=False))


def test_filter_accepts_paper_sized_object():
    check_filter(np.array([0.03, 0.06, 0.1]), 5e-5, ObjectConfig())


def test_implausible_size_fails_even_without_filter():
    with pytest.raises(ObjectError, match="wrong units") as err:
        check_plausible(np.array([100.0, 3.0, 1.0]), ObjectConfig(apply_filter=False))
    assert err.value.code == "implausible_size"
    check_plausible(np.array([0.1, 0.05, 0.02]), ObjectConfig())
