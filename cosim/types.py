"""FMI variable types as the master moves them: which connections are allowed (no silent
narrowing), how a value is checked and converted for a variable, how it is recorded.

Type names are the FMUs' own: FMI 3.0's Float32, Float64, Int8 … UInt64, Boolean, String,
Binary, Enumeration (Clock is not supported) and FMI 2.0's Real (the same as Float64) and
Integer (the same as Int32); a Python controller's ports are Real.
"""

from __future__ import annotations

import math

import numpy as np

from .system import CosimError

SAME = {"Real": "Float64", "Integer": "Int32"}  # FMI 2.0 names of FMI 3.0 types
FLOAT_BITS = {"Float64": 53, "Float32": 24}  # significand bits: the integers a float holds exactly
INTEGER_RANGES = {f"{sign}Int{bits}": ((0, 2**bits - 1) if sign else (-(2 ** (bits - 1)), 2 ** (bits - 1) - 1))
                  for sign in ("", "U") for bits in (8, 16, 32, 64)}
OTHER = ("Boolean", "String", "Binary", "Enumeration")
KNOWN = (*SAME, *FLOAT_BITS, *INTEGER_RANGES, *OTHER)


def canonical(kind: str) -> str:
    """The FMI 3.0 name of a type (Real -> Float64, Integer -> Int32)."""
    return SAME.get(kind, kind)


def is_float(kind: str) -> bool:
    """A Float64 / Float32 / Real variable: its values travel on the master's float64 bus."""
    return canonical(kind) in FLOAT_BITS


def widens(source: str, target: str) -> bool:
    """Whether every value of type `source` is a value of type `target` (the same type, a wider
    float, a wider integer range, or integers a float holds exactly); SSP 2.0 leaves other
    conversions to the implementation, and this master refuses them."""
    s, t = canonical(source), canonical(target)
    if s == t:
        return s in KNOWN
    if s == "Float32" and t == "Float64":
        return True
    if s in INTEGER_RANGES and t in INTEGER_RANGES:
        (lo, hi), (tlo, thi) = INTEGER_RANGES[s], INTEGER_RANGES[t]
        return tlo <= lo and hi <= thi
    if s in INTEGER_RANGES and t in FLOAT_BITS:
        lo, hi = INTEGER_RANGES[s]
        return max(-lo, hi) <= 2 ** FLOAT_BITS[t]
    return False


def transfer(target: str):
    """The conversion of a value passed on to an input of type `target` (from a type that widens to it)."""
    return float if is_float(target) else int if canonical(target) in INTEGER_RANGES else (lambda x: x)


def dtype(kind: str):
    """The numpy dtype of a recorded column: float64, int64 / uint64 (integers exact), bool, or object."""
    k = canonical(kind)
    if k in FLOAT_BITS:
        return np.float64
    if k in INTEGER_RANGES or k == "Enumeration":
        return np.uint64 if k.startswith("UInt") else np.int64
    return bool if k == "Boolean" else object


def text(value) -> str:
    """A recorded value as CSV text: floats as repr (round-trip exact), integers whole, Booleans
    1 / 0, Binary as hex, String as it is."""
    if isinstance(value, (bool, np.bool_)):
        return "1" if value else "0"
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    if isinstance(value, (bytes, bytearray)):
        return bytes(value).hex()
    return str(value)


def checked(kind: str, value, where: str, items: dict | None = None):
    """`value` (a Python value, or the text of an SSV value) as a value of type `kind`, or a
    CosimError naming `where` and the constraint: a float from any number a float holds exactly,
    an integer within its type's range (no fraction), a Boolean from true / false / 1 / 0, a
    Binary from hex text, an Enumeration one of `items` (name -> value) when given."""
    k = canonical(kind)
    if k in FLOAT_BITS:
        number = _number(value, where, integral=False)
        if isinstance(number, int) and abs(number) > 2 ** FLOAT_BITS[k]:
            raise CosimError(f"{where}: {value!r} is not exact as a {kind}")
        x = float(number)
        if math.isnan(x):
            raise CosimError(f"{where}: {value!r} is not a number")
        if k == "Float32" and math.isfinite(x) and abs(x) > 3.4028234663852886e38:
            raise CosimError(f"{where}: {value!r} is outside the range of a Float32")
        return x
    if k in INTEGER_RANGES or k == "Enumeration":
        if k == "Enumeration" and isinstance(value, str) and items and value in items:
            return items[value]
        number = _number(value, where, integral=True)
        lo, hi = INTEGER_RANGES["Int64" if k == "Enumeration" else k]
        if not lo <= number <= hi:
            raise CosimError(f"{where}: {value!r} is outside the range of a {kind} [{lo}, {hi}]")
        if k == "Enumeration" and items and number not in items.values():
            raise CosimError(f"{where}: {value!r} is not one of the enumeration's values "
                             f"({', '.join(f'{n}={v}' for n, v in items.items())})")
        return number
    if k == "Boolean":
        if isinstance(value, bool):
            return value
        flag = {"true": True, "false": False, "1": True, "0": False}.get(str(value).strip().lower()) \
            if isinstance(value, (int, str)) else None
        if flag is None:
            raise CosimError(f"{where}: {value!r} is not a Boolean (true or false)")
        return flag
    if k == "Binary":
        if isinstance(value, (bytes, bytearray)):
            return bytes(value)
        try:
            return bytes.fromhex(str(value))
        except ValueError:
            raise CosimError(f"{where}: {value!r} is not Binary (hexadecimal digits, two per byte)") from None
    if k == "String":
        if not isinstance(value, str):
            raise CosimError(f"{where}: {value!r} is not a String")
        return value
    raise CosimError(f"{where}: variables of type {kind} are not supported")


def _number(value, where: str, integral: bool):
    """An int (when `value` is whole: an int, or text without a fraction) or a float, from a
    number or its text; integral: only an int (a float or text with a whole value counts)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, str, np.integer, np.floating)):
        raise CosimError(f"{where}: {value!r} is not {'an integer' if integral else 'a number'}")
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, str):
        try:
            return int(value.strip())
        except ValueError:
            try:
                value = float(value)
            except ValueError:
                raise CosimError(f"{where}: {value!r} is not {'an integer' if integral else 'a number'}") from None
    if integral:
        if not (math.isfinite(value) and value == int(value)):
            raise CosimError(f"{where}: {value!r} is not an integer")
        return int(value)
    return float(value)
