"""Objects with terms beyond the package's Apache-2.0 (the paper's CC BY-NC training objects):
a run that trains on them records it, and its policy says so wherever it is used."""

import pathlib

from graspxl_jax.control.choice import _terms
from graspxl_jax.control.policy import Policy
from graspxl_jax.objects import source_terms

PAPER_OBJECT = "../../shared/objects/graspxl_mixed_train/bottle_1/bottle_1.urdf"


def test_only_sources_from_a_folder_with_terms_carry_them():
    assert source_terms(["procedural:mug-0000", "objects/validation.txt"]) == []
    notes = source_terms(["procedural:mug-0000", PAPER_OBJECT, PAPER_OBJECT])
    assert len(notes) == 1 and "non-commercial" in notes[0]


def _policy(sources) -> Policy:
    manifest = {"identity": {"objects": [{"source": s, "id": "x", "name": "x"} for s in sources]}}
    return Policy(pathlib.Path("runs/p"), None, 1, 1, (), manifest)


def test_a_policy_trained_on_them_says_so():
    assert _policy(["procedural:mug-0000"]).terms == [] and _terms(_policy([])) is None
    note = _terms(_policy(["procedural:mug-0000", PAPER_OBJECT]))
    assert note.startswith("note: runs/p was trained on") and "CC BY-NC 4.0" in note
