"""The registered sources' options on the command line: :func:`add_source_options` gives a
parser every source's options (each as its :func:`~trial.grasp_sources.base.option` says: flag,
help, type), :func:`source_spec_from_args` turns the parsed arguments into the
:class:`~trial.grasp_sources.base.SourceSpec` of the chosen source and
:func:`check_source_options` checks what only loading shows (a checkpoint). A mistake is a
``trial.inputs.InputError`` naming the option (exit 2 through ``trial.cli.run_app``): an
option out of range, an unknown source, an option of another source than the one chosen.

An option of several sources (the same flag) is one command-line option; an app that runs
several sources at once takes every one's options (``others="ignore"``).
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Iterable, Mapping
from pathlib import Path

from trial.errors import GraspSourceError
from trial.grasp_sources.base import (
    SourceOptionError,
    SourceSpec,
    grasp_source_names,
    grasp_source_type,
)
from trial.inputs import InputError, check_number

__all__ = ["add_source_options", "check_source_options", "source_flags",
           "source_spec_from_args"]


def _dest(flag: str) -> str:
    return flag.lstrip("-").replace("-", "_")


def source_flags(sources: Iterable[str] | None = None) -> dict[str, list[tuple[str, object]]]:
    """{flag: [(source, its dataclass field), ...]} of the registered sources (or of
    ``sources``), in registration order of the flags."""
    out: dict[str, list[tuple[str, object]]] = {}
    for name in grasp_source_names() if sources is None else sources:
        for f in dataclasses.fields(grasp_source_type(name).options):
            out.setdefault(f.metadata["flag"], []).append((name, f))
    return out


def add_source_options(parser: argparse.ArgumentParser, *, sources: Iterable[str] | None = None,
                       defaults: Mapping[str, object] | None = None,
                       skip: Iterable[str] = ()) -> None:
    """Add the options of every registered source (of ``sources`` when given) to ``parser``,
    each defaulting to None (not given). ``defaults``: {flag: value} the app's own default of
    an option (its help shows it; :func:`source_spec_from_args` applies it); ``skip``: flags
    the app defines itself."""
    defaults = dict(defaults or {})
    for flag, owners in source_flags(sources).items():
        if flag in skip:
            continue
        meta = owners[0][1].metadata
        shown = defaults.get(flag, meta["default_text"])
        parser.add_argument(flag, type=meta["type"], default=None,
                            help=f"{meta['help']} (default: {shown})")


def source_spec_from_args(name: str, args: argparse.Namespace, *,
                          defaults: Mapping[str, object] | None = None, others: str = "error",
                          resolve_paths: bool = False, skip: Iterable[str] = ()) -> SourceSpec:
    """The spec of the registered source ``name`` from ``args`` (parsed with
    :func:`add_source_options`): each of its options as given, range-checked, else the app's
    ``defaults`` ({flag: value}), else the source's default. ``others``: ``"error"``, an option
    of another source given is an InputError; ``"ignore"`` (an app that runs several sources).
    ``resolve_paths``: path options made absolute; ``skip``: flags the app defines itself
    (as given to :func:`add_source_options`), left to the source's default."""
    try:
        kind = grasp_source_type(name)
    except GraspSourceError as error:
        raise InputError(str(error)) from error
    defaults = dict(defaults or {})
    values = {}
    own = set()
    for f in dataclasses.fields(kind.options):
        meta = f.metadata
        flag = meta["flag"]
        own.add(flag)
        if flag in skip:
            continue
        value = getattr(args, _dest(flag), None)
        if value is None:
            value = defaults.get(flag)
        if value is None:
            continue
        if meta["minimum"] is not None or meta["type"] in (int, float):
            check_number(flag, value, meta["minimum"], integer=meta["type"] is int)
        if meta["path"]:
            value = str(Path(value).resolve()) if resolve_paths else str(value)
        values[f.name] = value
    if others == "error":
        for flag, owners in source_flags().items():
            if flag not in own and flag not in skip and getattr(args, _dest(flag), None) \
                    is not None:
                which = " or ".join(source for source, _ in owners)
                raise InputError(f"{flag} is for the {which} source, not {name!r}")
    elif others != "ignore":
        raise ValueError(f"others must be 'error' or 'ignore', got {others!r}")
    return SourceSpec(name, kind.options(**values))


def check_source_options(spec: SourceSpec) -> None:
    """What only trying shows (``SourceOptions.check``: a checkpoint loaded), as an
    InputError naming the option's flag."""
    try:
        spec.options.check()
    except SourceOptionError as error:
        flags = {f.name: f.metadata["flag"] for f in dataclasses.fields(spec.options)}
        raise InputError(f"{flags.get(error.field, error.field)}: {error.reason}") from error
