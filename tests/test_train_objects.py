"""The training objects (`graspxl_jax.train.load_objects`): each source at every size of the run
config's ``objects.scale_variants``, each size an object prepared (and cached) on its own."""

import numpy as np
import pytest
import trimesh

from graspxl_jax.config import train_config
from graspxl_jax.errors import GraspXLError
from graspxl_jax.train import load_objects
from graspxl_jax.train.run import source_of_objects


@pytest.fixture(scope="module")
def box_file(tmp_path_factory):
    """A 6 x 4 x 3 cm box mesh (metres)."""
    path = tmp_path_factory.mktemp("objects") / "box.obj"
    trimesh.creation.box(extents=(0.06, 0.04, 0.03)).export(path)
    return path


def test_scale_variants_are_objects_of_their_own(box_file, tmp_path):
    objects = load_objects([str(box_file)], tmp_path / "cache", scales=(1.0, 0.8, 1.25))
    names = [s for s, _ in objects]
    assert names == [str(box_file), f"{box_file}@0.8", f"{box_file}@1.25"]
    extents = [np.ptp(np.concatenate(a.pieces), axis=0) for _, a in objects]
    np.testing.assert_allclose(extents[1] / extents[0], 0.8, rtol=1e-3)
    np.testing.assert_allclose(extents[2] / extents[0], 1.25, rtol=1e-3)
    masses = [a.mass for _, a in objects]
    assert masses[1] < masses[0] < masses[2]  # a smaller box is a lighter one
    assert len({a.id for _, a in objects}) == 3  # three cache entries
    # a resumed run gets its sources back from the listed names
    assert source_of_objects(names, (1.0, 0.8, 1.25)) == [str(box_file)]


def test_the_default_is_the_objects_as_given_and_bad_scales_are_refused(box_file, tmp_path):
    assert tuple(train_config("mano").objects.scale_variants) == (1.0,)
    with pytest.raises(GraspXLError, match="scale_variants"):
        load_objects([str(box_file)], tmp_path / "cache", scales=(1.0, 0.0))
