"""What a page may choose, checked on the server: every value the page sends is hostile.

viser's client sends a control's value as it likes (a dropdown's value need not be one of its
options, a number need not respect its bounds), and any page that reaches the server can send
anything. `check_choices` holds every `Choices` the app commits to `PageLimits`:

- the hand from the registered names (or the ``module:ATTR`` hand of the command line that
  started the app); the controller from the PD baseline, the shipped policy, or a policy
  directory named on that command line;
- a mesh, URDF or selector file only inside the folders the command line allows (by default
  the working directory and the upload folder), after resolving symlinks, with a URDF's meshes
  inside them too; page-given files are never glTF (its buffers may name any file);
- ``--set`` only as ``key=value`` pairs whose keys are on `PAGE_OVERRIDES`, with typed, bounded
  values, never a token starting with ``-``;
- K, the seed, the heading, roll and midpoint finite and bounded; the backend, the threads and
  the object cache as the command line set them.

`page_text` and `code_block` escape user text before it reaches the page's markdown (viser
renders its raw HTML, ``<script>`` included).
"""

from __future__ import annotations

import dataclasses
import json
import math
import pathlib
import re

from graspxl_jax.errors import GraspXLError

MAX_NUM = 64
"""Most objectives (worlds) of one run from the page."""

MAX_SEED = 2**31 - 1
MAX_UPLOAD_BYTES = 64 * 2**20
"""Largest upload (bytes), enforced while the bytes arrive."""

MAX_SELECTOR_CHARS = 20_000
"""Longest graspable selector (JSON characters) from the page."""

MAX_OVERRIDES = 16
PAGE_MESH_SUFFIXES = (".obj", ".stl", ".ply", ".off", ".urdf")
"""Files the page may name (glTF only from the command line: its buffers may name any file)."""

PAGE_OVERRIDES: dict[str, tuple[type, float, float]] = {
    "env.episode.grasp_steps": (int, 1, 500),
    "env.episode.hold_steps": (int, 0, 200),
    "env.episode.lift_steps": (int, 0, 200),
    "env.episode.lift_height": (float, 0.0, 0.5),
    "env.episode.start_distance": (float, 0.1, 1.0),
    "env.episode.displacement_limit": (float, 0.01, 1.0),
    "env.guidance.closure": (float, 0.0, 1.0),
    "env.guidance.close_distance": (float, 0.0, 0.2),
    "env.guidance.press": (float, 0.0, 0.05),
    "env.guidance.fingers": (bool, 0, 1),
    "env.guidance.wrist": (bool, 0, 1),
    "env.success.lift": (float, 0.0, 0.5),
    "env.success.midpoint": (float, 0.0, 0.5),
}
"""The page's ``--set`` keys (run config keys, as every command's ``--set`` spells them):
``key: (type, min, max)``."""

_NAME = re.compile(r"(?:procedural:)?([a-z_]{1,32})-(\d{1,6})")


class PageError(GraspXLError):
    """A value from the page that the app does not accept (shown in the page)."""


@dataclasses.dataclass(frozen=True)
class PageLimits:
    """What the page may choose beyond the command line's own choices.

    Attributes:
      hands: hand names the page offers (registered, plus the command line's ``module:ATTR``).
      policies: policy directories named on the command line (the page's other controllers
        are the shipped policy and the PD baseline).
      roots: resolved folders a page-given file may be in.
      max_num: most objectives K; max_upload_bytes: largest upload.
    """

    hands: tuple[str, ...]
    policies: tuple[str, ...] = ()
    roots: tuple[pathlib.Path, ...] = ()
    max_num: int = MAX_NUM
    max_upload_bytes: int = MAX_UPLOAD_BYTES


def confine(path: str | pathlib.Path, roots, what: str = "file") -> pathlib.Path:
    """``path`` resolved (symlinks followed, relative to the working directory), if inside one
    of ``roots``.

    Raises:
      PageError: outside every root (the message names the roots and the flag that adds one).
    """
    text = str(path)
    if not text.strip() or "\x00" in text:
        raise PageError(f"{what}: empty or invalid path")
    real = pathlib.Path(text).resolve()
    if not any(real.is_relative_to(r) for r in roots):
        allowed = ", ".join(str(r) for r in roots) or "none"
        raise PageError(
            f"{what} {text!r} is outside the folders this app may read ({allowed}); "
            "start the app with --allow-dir DIR to add one"
        )
    return real


def confine_mesh(path: str | pathlib.Path, roots) -> pathlib.Path:
    """A page-given mesh or URDF: `confine`d, a known suffix, and a URDF's meshes inside
    ``roots`` as well.

    Raises:
      PageError: outside the roots, another file type, or a URDF naming a mesh outside.
    """
    from graspxl_jax.objects.load import urdf_mesh_files

    real = confine(path, roots, "mesh file")
    if real.suffix.lower() not in PAGE_MESH_SUFFIXES:
        raise PageError(
            f"mesh file {str(path)!r}: the page takes {', '.join(PAGE_MESH_SUFFIXES)} "
            "(other formats from the command line)"
        )
    if real.suffix.lower() == ".urdf" and real.is_file():
        try:
            meshes = urdf_mesh_files(real)
        except GraspXLError as e:
            raise PageError(str(e)) from None
        for name, found in meshes:
            if found is not None:
                confine(found, roots, f"{real.name}'s mesh {name!r}")
    return real


def read_selector(selector, roots):
    """A page's graspable selector as data: JSON text, or a ``.json`` file inside ``roots``.

    Raises:
      PageError: too long, a file outside the roots, or not JSON.
    """
    from graspxl_jax.objects import parse_selector

    if selector is None or isinstance(selector, dict | list):
        return selector
    text = str(selector).strip()
    if not text:
        return None
    if text.endswith(".json"):
        real = confine(text, roots, "selector file")
        if not real.is_file():
            raise PageError(f"selector file {text!r} does not exist")
        if real.stat().st_size > MAX_SELECTOR_CHARS:
            raise PageError(f"selector file {text!r} is over {MAX_SELECTOR_CHARS} bytes")
        text = real.read_text(errors="replace")
    if len(text) > MAX_SELECTOR_CHARS:
        raise PageError(f"a selector is at most {MAX_SELECTOR_CHARS} characters")
    return parse_selector(text)


def page_int(value, name: str, lo: int, hi: int) -> int:
    """An integral page value within ``[lo, hi]``.

    Raises:
      PageError: not an integer (booleans, NaN and text included), or out of range.
    """
    if isinstance(value, bool):
        raise PageError(f"{name} must be an integer, got {value!r}")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise PageError(f"{name} must be an integer, got {str(value)[:40]!r}") from None
    if not math.isfinite(number) or number != int(number) or not lo <= number <= hi:
        raise PageError(f"{name} must be an integer in [{lo}, {hi}], got {str(value)[:40]}")
    return int(number)


def page_float(value, name: str, lo: float, hi: float) -> float:
    """A finite page number within ``[lo, hi]``.

    Raises:
      PageError: not a number, NaN or infinite, or out of range.
    """
    if isinstance(value, bool):
        raise PageError(f"{name} must be a number, got {value!r}")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise PageError(f"{name} must be a number, got {str(value)[:40]!r}") from None
    if not (math.isfinite(number) and lo <= number <= hi):
        raise PageError(f"{name} must be a finite number in [{lo}, {hi}], got {value!r}")
    return number


def page_vector(value, name: str, bound: float) -> tuple[float, float, float]:
    """Three finite numbers, each within ``[-bound, bound]``.

    Raises:
      PageError: another length, or a bad component.
    """
    try:
        items = list(value)
    except TypeError:
        raise PageError(f"{name} must be 3 numbers, got {str(value)[:40]!r}") from None
    if len(items) != 3:
        raise PageError(f"{name} must be 3 numbers, got {len(items)}")
    return tuple(page_float(x, name, -bound, bound) for x in items)


def page_overrides(text: str, trusted: tuple[str, ...] = ()) -> tuple[str, ...]:
    """The page's ``--set`` box as ``key=value`` tokens: each one of the command line's own
    (``trusted``), or a key on `PAGE_OVERRIDES` with a value of its type and bounds.

    Raises:
      PageError: a token that starts with ``-`` or is not ``key=value``, an unknown key, a
        value of the wrong type or out of its bounds, or too many tokens.
    """
    tokens = str(text).split()
    if len(tokens) > MAX_OVERRIDES + len(trusted):
        raise PageError(f"--set takes at most {MAX_OVERRIDES} key=value pairs from the page")
    return tuple(t if t in trusted else _override(t) for t in tokens)


def _override(token: str) -> str:
    """One checked ``key=value`` (the value normalised)."""
    if token.startswith("-"):
        raise PageError(f"--set takes key=value pairs, not flags ({token[:40]!r})")
    key, sep, value = token.partition("=")
    if not sep or key not in PAGE_OVERRIDES:
        keys = ", ".join(PAGE_OVERRIDES)
        raise PageError(f"--set {token[:60]!r}: the page may set only key=value of {keys}")
    kind, lo, hi = PAGE_OVERRIDES[key]
    if kind is bool:
        if value.lower() not in ("true", "false"):
            raise PageError(f"--set {key} must be true or false, got {value[:40]!r}")
        return f"{key}={value.lower() == 'true'}"
    if kind is int:
        if not re.fullmatch(r"\d{1,6}", value):
            raise PageError(f"--set {key} must be an integer in [{lo}, {hi}], got {value[:40]!r}")
        return f"{key}={page_int(value, key, lo, hi)}"
    if not re.fullmatch(r"[0-9.eE+-]{1,24}", value):
        raise PageError(f"--set {key} must be a number in [{lo}, {hi}], got {value[:40]!r}")
    return f"{key}={page_float(value, key, lo, hi)!r}"


def check_choices(choices, trusted, limits: PageLimits):
    """``choices`` if the page may commit them: each field is the command line's own
    (``trusted``) or passes the page's rules (module docstring).

    Returns:
      The `Choices`, with page-given paths resolved.

    Raises:
      PageError: the first field that does not pass.
    """
    c = choices
    if c.hand not in limits.hands and c.hand != trusted.hand:
        raise PageError(f"unknown hand {str(c.hand)[:60]!r}; this app offers {limits.hands}")
    allowed = {None, "pd", trusted.policy, *limits.policies}
    if c.policy not in allowed:
        raise PageError(
            f"policy {str(c.policy)[:80]!r} was not given on the app's command line "
            "(start it with --policy DIR to offer a policy directory)"
        )
    changes: dict = {}
    if c.object_path is not None and c.object_path != trusted.object_path:
        changes["object_path"] = str(confine_mesh(c.object_path, limits.roots))
    if c.object_name is not None and c.object_name != trusted.object_name:
        from graspxl_jax.objects.procedural import FAMILIES

        m = _NAME.fullmatch(str(c.object_name))
        if m is None or m.group(1) not in FAMILIES:
            raise PageError(
                f"unknown built-in object {str(c.object_name)[:60]!r}: <family>-<seed> with "
                f"family in {sorted(FAMILIES)}"
            )
    if c.heading is not None:
        changes["heading"] = page_vector(c.heading, "heading", 1e6)
    if c.rotation is not None:
        changes["rotation"] = page_float(c.rotation, "rotation", -2 * math.pi, 2 * math.pi)
    if c.midpoint is not None:
        changes["midpoint"] = page_vector(c.midpoint, "midpoint", 10.0)
    if c.graspable is not None:
        if not isinstance(c.graspable, dict | list):
            raise PageError("a graspable selector is a JSON object or list")
        if len(json.dumps(c.graspable)) > MAX_SELECTOR_CHARS:
            raise PageError(f"a selector is at most {MAX_SELECTOR_CHARS} characters")
    if c.mass is not None and c.mass != trusted.mass:
        from graspxl_jax.rollout.run import MAX_MASS_KG

        changes["mass"] = page_float(c.mass, "object mass (kg)", 1e-3, MAX_MASS_KG)
    changes["num"] = page_int(c.num, "objectives K", 1, max(limits.max_num, trusted.num))
    changes["seed"] = page_int(c.seed, "seed", 0, MAX_SEED)
    if tuple(c.overrides) != tuple(trusted.overrides):
        if not all(isinstance(t, str) and t.strip() == t and t for t in c.overrides):
            raise PageError("--set takes key=value pairs")
        page_overrides(" ".join(c.overrides), tuple(trusted.overrides))
    for field in ("backend", "threads", "object_cache"):
        if getattr(c, field) != getattr(trusted, field):
            raise PageError(f"{field} is set by the app's command line, not by the page")
    return c.replace(**changes)


_MARKDOWN = re.compile(r"([\\`*_{}\[\]()#+\-.!|~>=:])")


def page_text(text: object) -> str:
    """``text`` as literal markdown: no HTML, no markup, no links; lines kept as line breaks."""
    lines = str(text).splitlines() or [""]
    escaped = (
        _MARKDOWN.sub(r"\\\1", line).replace("&", "&amp;").replace("<", "&lt;") for line in lines
    )
    return "  \n".join(escaped)


def code_block(text: str) -> str:
    """``text`` in a fenced code block that its own backticks cannot close."""
    runs = [len(r) for r in re.findall(r"`+", text)]
    fence = "`" * max(3, 1 + max(runs, default=0))
    return f"{fence}\n{text}\n{fence}"
