"""The commands' shared helper: a `GraspXLError` becomes ``error: <message>`` on stderr and exit
status 2; anything else passes through."""

import pytest

from graspxl_jax.cli import ERROR_STATUS, BackendOptions, SetOption, exit_status, fail
from graspxl_jax.errors import GraspXLError, HandError
from graspxl_jax.options import frozen


def test_errors_exit_with_status_2_and_one_line(capsys):
    def broken():
        raise HandError("unknown hand 'x'")

    assert ERROR_STATUS == 2
    assert exit_status(broken) == 2
    assert capsys.readouterr().err == "error: unknown hand 'x'\n"
    assert exit_status(lambda: {"paths": 1}) == 0 and exit_status(lambda: 3) == 3
    assert fail("no dataset") == 2 and capsys.readouterr().err == "error: no dataset\n"
    with pytest.raises(ValueError):
        exit_status(lambda: int("x"))
    with pytest.raises(GraspXLError):
        exit_status(broken, errors=ValueError)


@frozen
class _Shared(BackendOptions, SetOption):
    pass


def test_shared_options_parse():
    args = _Shared.parse(["--backend", "native", "--threads", "2", "--set", "a=1", "--set", "b=2"])
    assert (args.backend, args.threads, args.set) == ("native", 2, ("a=1", "b=2"))
    with pytest.raises(SystemExit):
        _Shared.parse(["--threads", "0"])
