"""YAML reading and writing for scene files.

The loader is PyYAML's safe loader plus two fixes: ``1e-3`` and ``1.0e3`` are floats (YAML 1.2),
and a key repeated in one mapping is an error instead of silently keeping the last value.
"""

from __future__ import annotations

import re

import yaml

from granpetsc.errors import InputError


class SceneLoader(yaml.SafeLoader):
    """Safe YAML loader with YAML 1.2 exponent floats and duplicate-key detection."""


SceneLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def _construct_mapping(loader, node, deep=False):
    loader.flatten_mapping(node)
    seen = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    "while reading a mapping",
                    node.start_mark,
                    f"duplicate key {key!r} (first given on line {seen[key] + 1})",
                    key_node.start_mark,
                )
            seen[key] = key_node.start_mark.line
        except TypeError:
            pass  # unhashable key: PyYAML reports it below
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


SceneLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def yaml_error_message(exc: yaml.YAMLError, source: str) -> str:
    """One-paragraph description of a YAML error, with line and column (1-based)."""
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    problem = getattr(exc, "problem", None) or str(exc)
    context = getattr(exc, "context", None)
    detail = f"{problem} ({context})" if context else problem
    return (
        f"YAML syntax error in {source}{where}: {detail}. Check the indentation, the colons after "
        "keys and the brackets of flow mappings {...} and lists [...] on that line and the one before."
    )


def load_yaml(text: str, source: str = "<string>"):
    """Parse one YAML document with :class:`SceneLoader`; InputError (key None) on a syntax error."""
    try:
        return yaml.load(text, Loader=SceneLoader)
    except yaml.YAMLError as exc:
        raise InputError(yaml_error_message(exc, source)) from None


def parse_value(text: str, key: str):
    """A ``--set`` value: a YAML scalar or flow value (``0.7``, ``8d``, ``[8, 32]``, ``null``)."""
    if text.strip() == "":
        return None
    try:
        return yaml.load(text, Loader=SceneLoader)
    except yaml.YAMLError as exc:
        raise InputError(
            f"cannot read the --set value {text!r} as a YAML value: {getattr(exc, 'problem', exc)}. "
            "Use a number, a string, true/false, null, or a flow list such as [8, 32].",
            key=key,
        ) from None


def dump_yaml(data) -> str:
    """``data`` (plain dicts, lists, scalars) as block YAML with leaf mappings and lists in flow style."""
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, allow_unicode=True, width=100)
