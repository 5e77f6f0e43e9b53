"""A command's options, declared once: a dataclass whose fields carry each option's type, default
and help, from which its argparse parser is built and into which the parsed flags are read back
(after CleanRL's ``Args``).

A field ``name`` is the option ``--name`` (underscores as dashes), declared with ``option``. Its
type annotation says what the option takes: ``bool``, a setting ``--name/--no-name`` (or, made
with ``switch``, a flag that is off unless given); ``int``, ``float``, ``str`` or ``Path``, one
value (``X | None``: the option may be left out); ``tuple[str, ...]``, one or more values. A field
without a default is a required option. ``option`` adds the help text, the choices, a ``parse``
function in place of the type's own (argparse reports what it refuses, in one line), a metavar,
and ``one_of``: a group of options of which at most one (with ``one_required``, exactly one) may
be given. A ``Mapping`` field made with ``options_of`` holds the options of another dataclass's
fields (the hyperparameters of ``DQNConfig``), listed in a group of their own.

This module imports nothing of the package.
"""

from __future__ import annotations

import argparse
import dataclasses
import types
import typing
from collections.abc import Callable, Collection
from pathlib import Path
from typing import Any

REQUIRED: Any = dataclasses.MISSING
"""The default of an option that must be given."""


class OptionError(ValueError):
    """A combination of options that cannot work, reported as argparse reports a bad flag
    (the command's usage, then ``PROG: error: ...``; exit status 2)."""


def option(default: Any = REQUIRED, help: str = "", *, choices: Collection[str] | None = None,
           parse: Callable[[str], Any] | None = None, metavar: str | None = None,
           one_of: str | None = None, one_required: bool = False,
           show_default: bool = False) -> Any:
    """A dataclass field declaring one option (see the module docstring); ``show_default`` ends
    its help with ``(default: ...)``."""
    metadata = {"help": help, "choices": choices, "parse": parse, "metavar": metavar,
                "one_of": one_of, "one_required": one_required, "show_default": show_default}
    return dataclasses.field(default=default, metadata=metadata)


def switch(help: str, one_of: str | None = None) -> Any:
    """A flag that is off unless given (``--no-progress``); ``one_of`` as for ``option``."""
    return dataclasses.field(default=False,
                             metadata={"help": help, "switch": True, "one_of": one_of})


def options_of(cls: type, title: str, skip: Collection[str] = ()) -> Any:
    """A field holding, by name, the options of ``cls``'s fields other than ``skip`` (each help
    text from the field's ``help`` metadata, its default shown), listed under ``title``."""
    return dataclasses.field(default_factory=dict,
                             metadata={"options_of": cls, "title": title, "skip": tuple(skip)})


def _value_type(hint: Any) -> tuple[Any, bool]:
    """(the type an option's value has, whether it takes one or more values) of ``hint``,
    ``X | None`` read as ``X``."""
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        (hint,) = [arg for arg in typing.get_args(hint) if arg is not type(None)]
    if typing.get_origin(hint) is tuple:
        return typing.get_args(hint)[0], True
    return hint, False


def _add_option(target: Any, f: dataclasses.Field, hint: Any, groups: dict[str, Any],
                show_default: bool = False, type_metavar: bool = False) -> None:
    meta = f.metadata
    text = meta.get("help", "")
    if show_default or meta.get("show_default"):
        text = f"{text} (default: {f.default})"
    kwargs: dict[str, Any] = {"help": text.replace("%", "%%")}
    if f.default is REQUIRED:
        kwargs["required"] = True
    else:
        kwargs["default"] = f.default
    kind, many = _value_type(hint)
    if kind is bool:
        kwargs["action"] = "store_true" if meta.get("switch") else argparse.BooleanOptionalAction
    else:
        if meta.get("parse") or kind in (int, float, Path):
            kwargs["type"] = meta.get("parse") or kind
        if meta.get("choices") is not None:
            kwargs["choices"] = meta["choices"]
        if many:
            kwargs["nargs"] = "+"
        if meta.get("metavar"):
            kwargs["metavar"] = meta["metavar"]
        elif type_metavar and kind in (int, float):
            kwargs["metavar"] = kind.__name__.upper()
    if meta.get("one_of"):
        name = meta["one_of"]
        if name not in groups:
            groups[name] = target.add_mutually_exclusive_group(
                required=meta.get("one_required", False))
        target = groups[name]
    target.add_argument("--" + f.name.replace("_", "-"), **kwargs)


def add_options(parser: argparse.ArgumentParser, cls: type) -> argparse.ArgumentParser:
    """Add an option to ``parser`` for every field of the dataclass ``cls``, in field order."""
    hints = typing.get_type_hints(cls)
    groups: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        inner = f.metadata.get("options_of")
        if inner is None:
            _add_option(parser, f, hints[f.name], groups)
            continue
        group = parser.add_argument_group(f.metadata["title"])
        inner_hints = typing.get_type_hints(inner)
        for g in dataclasses.fields(inner):
            if g.name not in f.metadata["skip"]:
                _add_option(group, g, inner_hints[g.name], groups, show_default=True,
                            type_metavar=True)
    return parser


def read_options(cls: type, namespace: argparse.Namespace) -> Any:
    """The ``cls`` that argparse's ``namespace`` (of a parser ``add_options`` built) holds."""
    values: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        inner = f.metadata.get("options_of")
        if inner is not None:
            values[f.name] = {g.name: getattr(namespace, g.name) for g in dataclasses.fields(inner)
                              if g.name not in f.metadata["skip"]}
        else:
            value = getattr(namespace, f.name)
            values[f.name] = tuple(value) if isinstance(value, list) else value
    return cls(**values)


def int_at_least(minimum: int, words: str) -> Callable[[str], int]:
    """A ``parse`` function: an integer >= ``minimum``, refused by value otherwise (``words``:
    what a smaller one is)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{text!r} is {words}")
        return value

    return parse


positive_int = int_at_least(1, "not a positive integer")
non_negative_int = int_at_least(0, "negative")


def positive_float(text: str) -> float:
    """A ``parse`` function: a finite number > 0, refused by value otherwise."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"{text!r} is not a positive number")
    return value
