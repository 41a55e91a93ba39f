"""What a result records about where it ran: the commit, from git or from the environment."""

import re

from graspxl_jax import provenance


def test_the_record_names_this_checkout_s_commit(monkeypatch):
    monkeypatch.delenv(provenance.COMMIT_ENV, raising=False)
    commit = provenance._commit()
    assert commit is not None and re.fullmatch(r"[0-9a-f]{12}(\+dirty)?", commit), commit


def test_the_environment_names_the_commit_where_git_cannot(monkeypatch):
    monkeypatch.setenv(provenance.COMMIT_ENV, "0123456789ab")
    assert provenance._commit() == "0123456789ab"
