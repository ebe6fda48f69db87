"""YAML reading and writing for scene files.

The loader is PyYAML's safe loader plus two fixes: ``1e-3`` and ``1.0e3`` are floats (YAML 1.2),
and a key repeated in one mapping is an error instead of silently keeping the last value.
"""

from __future__ import annotations

import re

import yaml

from granpetsc.errors import InputError, shorten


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


#: Deepest nesting of mappings and lists a scene may have (a real scene needs 3 or 4 levels).
MAX_DEPTH = 32


def _too_deep(source: str) -> InputError:
    return InputError(
        f"{source} nests mappings or lists more than {MAX_DEPTH} levels deep; a scene needs at "
        "most a few (section, plugin, parameter). Flatten the value or remove the stray brackets.")


def check_depth(data, source: str = "<string>"):
    """``data`` unchanged if its lists/mappings nest at most :data:`MAX_DEPTH` deep (iterative)."""
    stack = [(data, 0)]
    while stack:
        node, depth = stack.pop()
        if isinstance(node, (dict, list, tuple)):
            if depth >= MAX_DEPTH:
                raise _too_deep(source)
            children = node.values() if isinstance(node, dict) else node
            stack.extend((child, depth + 1) for child in children)
    return data


def _load(text: str, source: str):
    try:
        return check_depth(yaml.load(text, Loader=SceneLoader), source)
    except RecursionError:  # PyYAML composes nested nodes recursively
        raise _too_deep(source) from None


def load_yaml(text: str, source: str = "<string>"):
    """Parse one YAML document with :class:`SceneLoader`; InputError (key None) on a syntax error
    or nesting deeper than :data:`MAX_DEPTH`."""
    try:
        return _load(text, source)
    except yaml.YAMLError as exc:
        raise InputError(yaml_error_message(exc, source)) from None


def load_yaml_file(path, what: str):
    """:func:`load_yaml` of the file ``path``; InputError naming the ``what`` (e.g. "scene
    file") when it is missing or unreadable."""
    try:
        text = open(path, encoding="utf-8").read()
    except FileNotFoundError:
        raise InputError(f"{what} {str(path)!r} not found.") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read {what} {str(path)!r}: {exc}.") from None
    return load_yaml(text, str(path))


def parse_value(text: str, key: str):
    """A ``--set`` value: a YAML scalar or flow value (``0.7``, ``8d``, ``[8, 32]``, ``null``)."""
    if text.strip() == "":
        return None
    try:
        return _load(text, f"the --set value of {key}")
    except yaml.YAMLError as exc:
        raise InputError(
            f"cannot read the --set value {shorten(text)} as a YAML value: {getattr(exc, 'problem', exc)}. "
            "Use a number, a string, true/false, null, or a flow list such as [8, 32].",
            key=key,
        ) from None


#: libyaml's safe dumper where PyYAML has it: the same text as yaml.SafeDumper (every scene of
#: configs/ and tools/scenes/), 5× faster (0.23 ms against 1.17 ms for a scene)
_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def dump_yaml(data) -> str:
    """``data`` (plain dicts, lists, scalars) as block YAML with leaf mappings and lists in flow style."""
    return yaml.dump(data, Dumper=_DUMPER, sort_keys=False, default_flow_style=None,
                     allow_unicode=True, width=100)
