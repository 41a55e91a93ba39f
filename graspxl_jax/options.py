"""A command's options as one frozen dataclass; its argparse parser is derived from the fields.

One field is one flag: ``object_cache`` is ``--object-cache``. What argparse needs besides the
name and the default (help, metavar, choices, nargs, const, action, type) rides in the field's
metadata, written with `option`. The rest follows from the field:

- the parser's default is the field's (a ``default_factory`` is called when the parser is
  built, so ``$GRASPXL_DATA`` is read then); a field without a default is a required flag;
- ``bool`` is a switch (``store_true``); ``int`` and ``float`` (or ``| None``) convert;
  ``tuple[X, ...]`` takes ``nargs="+"`` unless the option says otherwise;
- ``option(positional=True)`` is a positional argument; ``option(group="who")`` puts the flag
  in a mutually exclusive group (required when the class lists it in ``REQUIRED_GROUPS``).

`Options.from_args` turns the parsed namespace back into the dataclass (lists as tuples), so a
command reads ``opts.object_cache`` from one typed value, and a caller that has no command line
(the app) builds the same dataclass directly. `Options.argv` writes the flags of a value (its
fields that differ from the defaults), so a command line can be shown for it.

>>> @frozen
... class Hello(Options):
...     PROG = "hello"
...     name: str = option("world", help="who to greet")
...     loud: bool = option(False, help="shout")
>>> Hello.parse(["--name", "you"])
Hello(name='you', loud=False)
>>> Hello(loud=True).argv()
['--loud']
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import types
import typing
from typing import Any, ClassVar

_KEY = "graspxl_jax.options"  # the metadata key of `option`'s settings


def option(
    default: Any = dataclasses.MISSING,
    *,
    default_factory: Any = dataclasses.MISSING,
    positional: bool = False,
    group: str | None = None,
    **argparse_settings: Any,
) -> Any:
    """A dataclass field that is one command-line argument.

    Args:
      default, default_factory: as `dataclasses.field` (neither: a required flag).
      positional: a positional argument (``names``), not a ``--flag``.
      group: the mutually exclusive group the flag belongs to.
      argparse_settings: passed to ``add_argument`` (``help``, ``metavar``, ``choices``,
        ``nargs``, ``const``, ``action``, ``type``). ``choices`` may be a function of no
        arguments, called when the parser is built (to import a heavy module only then).
    """
    metadata = {_KEY: dict(positional=positional, group=group, settings=argparse_settings)}
    return dataclasses.field(default=default, default_factory=default_factory, metadata=metadata)


def frozen(cls):
    """``@dataclasses.dataclass(frozen=True, kw_only=True)``: how every options class is made
    (keyword-only, so shared fields with defaults may come before required ones)."""
    return dataclasses.dataclass(frozen=True, kw_only=True)(cls)


class _Removed(argparse.Action):
    """A flag that no longer exists: argparse's usage error saying what replaced it."""

    def __init__(self, option_strings, dest, hint: str = "", **kwargs):
        super().__init__(option_strings, dest, nargs="?", help=argparse.SUPPRESS, **kwargs)
        self.hint = hint

    def __call__(self, parser, namespace, values, option_string=None):
        parser.error(f"{option_string} was removed: {self.hint}")


def _unwrap(hint):
    """``X`` of ``X | None``."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        rest = [a for a in typing.get_args(hint) if a is not type(None)]
        return rest[0] if len(rest) == 1 else str
    return hint


def _default(f: dataclasses.Field) -> Any:
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return f.default


class Options:
    """What every options class shares: the parser derived from its fields, and back.

    Class settings (``ClassVar``, not fields): ``PROG`` and ``DESCRIPTION`` (the parser's;
    default: the docstring of the module that defines the class), ``RAW_DESCRIPTION`` (keep
    the description's line breaks), ``REQUIRED_GROUPS`` (exclusive groups of which one flag
    must be given) and ``REMOVED`` (old flag -> what to use instead).
    """

    PROG: ClassVar[str | None] = None
    DESCRIPTION: ClassVar[str | None] = None
    RAW_DESCRIPTION: ClassVar[bool] = False
    REQUIRED_GROUPS: ClassVar[tuple[str, ...]] = ()
    REMOVED: ClassVar[dict[str, str]] = {}

    @classmethod
    def _fields(cls) -> list[dataclasses.Field]:
        """The fields, the class's own first (shared options come after, as in ``--help``)."""
        own = cls.__dict__.get("__annotations__", {})
        fields = {f.name: f for f in dataclasses.fields(cls)}
        first = [fields[name] for name in own if name in fields]
        return first + [f for name, f in fields.items() if name not in own]

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
        """Add an argument per field to ``parser`` (a subcommand's too); returns it."""
        hints = typing.get_type_hints(cls)
        groups: dict[str, Any] = {}
        for f in cls._fields():
            meta = f.metadata.get(_KEY, dict(positional=False, group=None, settings={}))
            kw = dict(meta["settings"])
            if callable(kw.get("choices")):
                kw["choices"] = kw["choices"]()
            kind = _unwrap(hints[f.name])
            if kind is bool and "action" not in kw:
                kw["action"] = "store_true"
            elif typing.get_origin(kind) is tuple:
                if kw.get("action") not in ("append", "extend") or "nargs" in kw:
                    kw.setdefault("nargs", "+")
                item = typing.get_args(kind)[0]
                if item in (int, float):
                    kw.setdefault("type", item)
            elif kind in (int, float) and "action" not in kw:
                kw.setdefault("type", kind)
            default = _default(f)
            if meta["positional"]:
                if default is not dataclasses.MISSING:
                    kw["default"] = list(default) if isinstance(default, tuple) else default
                parser.add_argument(f.name, **kw)
                continue
            if default is dataclasses.MISSING:
                kw["required"] = True
            else:
                kw["default"] = list(default) if isinstance(default, tuple) else default
            where = parser
            if meta["group"] is not None:
                if meta["group"] not in groups:
                    required = meta["group"] in cls.REQUIRED_GROUPS
                    groups[meta["group"]] = parser.add_mutually_exclusive_group(required=required)
                where = groups[meta["group"]]
            where.add_argument("--" + f.name.replace("_", "-"), dest=f.name, **kw)
        for flag, hint in cls.REMOVED.items():
            parser.add_argument(flag, action=_Removed, hint=hint, dest=f"removed {flag}")
        return parser

    @classmethod
    def parser(cls) -> argparse.ArgumentParser:
        """The command's argument parser."""
        formatter = argparse.RawDescriptionHelpFormatter if cls.RAW_DESCRIPTION else None
        return cls.add_arguments(
            argparse.ArgumentParser(
                prog=cls.PROG,
                description=cls.DESCRIPTION or sys.modules[cls.__module__].__doc__,
                **({"formatter_class": formatter} if formatter else {}),
            )
        )

    @classmethod
    def from_args(cls, namespace: argparse.Namespace):
        """The options of a parsed namespace (list values as tuples)."""
        values = {}
        for f in dataclasses.fields(cls):
            value = getattr(namespace, f.name)
            values[f.name] = tuple(value) if isinstance(value, list) else value
        return cls(**values)

    @classmethod
    def parse(cls, argv: list[str] | None = None):
        """`from_args` of `parser`'s ``parse_args(argv)`` (argparse exits on bad usage)."""
        return cls.from_args(cls.parser().parse_args(argv))

    def argv(self) -> list[str]:
        """The command-line arguments of these options: each field that differs from its
        default (a value starting with ``-`` as ``--flag=value``, which argparse reads)."""
        out: list[str] = []
        for f in self._fields():
            value, default = getattr(self, f.name), _default(f)
            if default is not dataclasses.MISSING and value == default:
                continue
            if f.metadata.get(_KEY, {}).get("positional"):
                out += [str(v) for v in (value if isinstance(value, tuple) else [value])]
                continue
            flag = "--" + f.name.replace("_", "-")
            if value is True:
                out.append(flag)
            elif isinstance(value, tuple):
                settings = f.metadata.get(_KEY, {}).get("settings", {})
                if settings.get("action") == "append":
                    for v in value:
                        out += [flag, str(v)]
                else:
                    out += [flag, *map(str, value)]
            elif value is not None and value is not False:
                text = str(value)
                out += [f"{flag}={text}"] if text.startswith("-") else [flag, text]
        return out
