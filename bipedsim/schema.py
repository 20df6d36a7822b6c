"""A small declarative validator for TOML tables (scenarios, robot descriptions, controller parameters).

Every error names the source (file or command-line option), the dotted key and what was expected,
so a user never sees a traceback from deep inside MuJoCo for a typo in a scenario.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping

from bipedsim.errors import InputError

_REQUIRED = object()


@dataclass(frozen=True)
class Field:
    """One value of a table.

    Attributes:
        kind: `float`, `int`, `str`, `bool`, `list` or `dict` (free-form table of finite numbers).
        item: for lists, the kind of the items: `float` (finite numbers), `str` (names), `tuple`
            (pairs of names), `list` (lists of finite numbers) or `dict` (tables, validated by the caller);
            for tables, `float` (finite numbers), `str` (names) or `object` (anything, validated by the caller).
        default: value used when the key is absent; omit to make the key required.
        doc: what the value means, with units.
        choices: allowed values (for strings), or a callable returning them (resolved lazily).
        minimum / maximum: inclusive bounds for numbers.
        positive: the number must be > 0.
        inherit: a dotted key of the document that encloses this table (e.g. `scene.slope_deg` of the
            scenario that sets a controller's parameters) whose value the key takes when it is absent,
            validated as this field; `validate` resolves it when given that document as `context`,
            and falls back on `default` without one.
    """

    kind: type
    default: Any = _REQUIRED
    item: type = float
    doc: str = ""
    choices: tuple[str, ...] | Callable[[], tuple[str, ...]] | None = None
    minimum: float | None = None
    maximum: float | None = None
    positive: bool = False
    inherit: str = ""

    @property
    def required(self) -> bool:
        return self.default is _REQUIRED


Schema = Mapping[str, "Field | Schema"]

_KIND_NAMES = {
    float: "a finite number",
    int: "an integer",
    str: "a string",
    bool: "true or false",
    list: "a list",
    dict: "a table of finite numbers",
}


def read_text(path, kind: str) -> str:
    """A file's UTF-8 text, `kind` (e.g. 'TOML') naming what it should hold in the error.

    Raises:
        InputError: the file cannot be read or is not UTF-8 text; the message names the file.
    """
    try:
        return path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise InputError(f"{path}: cannot be read: {exc.strerror or exc}") from exc
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: not valid {kind}: not UTF-8 text (byte {exc.start})") from exc


def _finite_number(value: Any) -> bool:
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:  # an integer beyond the range of a float (TOML integers have no bound in tomllib)
        return False


def _pair_of_names(value: Any) -> bool:
    return isinstance(value, list) and len(value) == 2 and all(isinstance(x, str) for x in value)


_LIST_ITEMS = {
    float: (_finite_number, "finite numbers"),
    str: (lambda x: isinstance(x, str), "names"),
    tuple: (_pair_of_names, "pairs of names"),
    dict: (lambda x: isinstance(x, dict), "tables"),
    list: (lambda x: isinstance(x, list) and len(x) > 0 and all(_finite_number(v) for v in x), "lists of finite numbers"),
}


def _shown(value: Any) -> str:
    """repr(value), cut short: a message quotes what it got, not a 4000-digit integer."""
    text = repr(value)
    return text if len(text) <= 80 else f"{text[:60]}... ({len(text)} characters)"


def _fail(source: str, key: str, message: str) -> InputError:
    return InputError(f"{source}: key '{key}': {message}")


def _check_value(value: Any, field: Field, source: str, key: str) -> Any:
    expected = _KIND_NAMES[field.kind]
    if field.kind is float:
        if not _finite_number(value):
            raise _fail(source, key, f"expected {expected}, got {_shown(value)}")
        value = float(value)
    elif field.kind is int:
        if not isinstance(value, int) or isinstance(value, bool):
            raise _fail(source, key, f"expected {expected}, got {_shown(value)}")
    elif field.kind is list:
        item_ok, item_name = _LIST_ITEMS[field.item]
        if not isinstance(value, list) or not all(item_ok(x) for x in value):
            raise _fail(source, key, f"expected a list of {item_name}, got {_shown(value)}")
        if field.item is float:
            value = [float(x) for x in value]
        elif field.item is list:
            value = [[float(v) for v in row] for row in value]
        else:
            value = list(value)
    elif field.kind is dict:
        if not isinstance(value, dict):
            raise _fail(source, key, f"expected a table, got {_shown(value)}")
        if field.item is object:  # a free-form table, validated by whoever owns it
            return dict(value)
        if field.item is str:  # a table of names
            for name, x in value.items():
                if not isinstance(x, str):
                    raise _fail(source, f"{key}.{name}", f"expected a name, got {_shown(x)}")
            return dict(value)
        for name, x in value.items():
            if not _finite_number(x):
                raise _fail(source, f"{key}.{name}", f"expected a finite number, got {_shown(x)}")
        value = {name: float(x) for name, x in value.items()}
    elif not isinstance(value, field.kind):
        raise _fail(source, key, f"expected {expected}, got {_shown(value)}")

    if field.kind in (float, int):
        if field.positive and value <= 0:
            raise _fail(source, key, f"expected a positive number, got {_shown(value)}")
        if field.minimum is not None and value < field.minimum:
            raise _fail(source, key, f"expected a number >= {field.minimum}, got {_shown(value)}")
        if field.maximum is not None and value > field.maximum:
            raise _fail(source, key, f"expected a number <= {field.maximum}, got {_shown(value)}")
    if field.choices is not None:
        choices = field.choices() if callable(field.choices) else field.choices
        if value not in choices:
            raise _fail(source, key, f"expected one of {', '.join(choices)}; got {_shown(value)}")
    return value


def validate(raw: Mapping[str, Any], schema: Schema, source: str, prefix: str = "",
             context: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Check `raw` against `schema`; return a new dict with defaults filled in: a field's `inherit`
    key of the (validated) enclosing document `context`, if given, else its `default`.

    Raises:
        InputError: for an unknown key, a missing required key, a wrong type, a non-finite number,
            a value out of range or not among the choices (an inherited value's message names the
            key it came from too).
    """
    if not isinstance(raw, Mapping):
        raise _fail(source, prefix.rstrip(".") or "<top>", f"expected a table, got {_shown(raw)}")
    unknown = sorted(set(raw) - set(schema))
    if unknown:
        valid = f"valid keys here: {', '.join(schema)}" if schema else "this table takes no keys"
        raise _fail(source, prefix + unknown[0], f"unknown key; {valid}")
    result: dict[str, Any] = {}
    for name, entry in schema.items():
        key = prefix + name
        if isinstance(entry, Field):
            if name in raw:
                result[name] = _check_value(raw[name], entry, source, key)
            elif entry.inherit and context is not None:
                result[name] = _inherited(entry, context, source, key)
            elif entry.required:
                raise _fail(source, key, f"missing; expected {_KIND_NAMES[entry.kind]} ({entry.doc})")
            else:
                result[name] = entry.default
        else:
            result[name] = validate(raw.get(name, {}), entry, source, key + ".", context)
    return result


def _inherited(field: Field, context: Mapping[str, Any], source: str, key: str) -> Any:
    """The value of `field.inherit` in `context`, checked as `field` (the message names both keys)."""
    value: Any = context
    for part in field.inherit.split("."):
        if not isinstance(value, Mapping) or part not in value:
            raise _fail(source, key, f"takes its value from '{field.inherit}', which is not a key here")
        value = value[part]
    try:
        return _check_value(value, field, source, key)
    except InputError as exc:
        raise InputError(f"{exc} (from '{field.inherit}')") from None
