"""Case files (TOML): loading, built-in cases and field validation.

A case is a TOML file with the sections ``[water]``, ``[hull]``, ``[propeller]`` and
``[conditions]``. Each command reads and validates only the sections it uses. Every
problem is reported as one line naming the file, the key and the allowed range
(:class:`diffprop.errors.CaseError`); keys a section does not know are errors.

Usage inside a command::

    case = load_case("uv120")              # built-in name or a path
    hull = case.section("hull")            # Section, or CaseError if missing
    length = hull.number("length_m", gt=0.0, le=500.0)
    k = hull.number_or_choice("form_factor", ("hoerner",), ge=0.0, le=2.0)
    hull.finish()                          # unknown keys -> CaseError
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from diffprop.errors import CaseError

_MISSING = object()


def builtin_case_names() -> list[str]:
    """Names of the cases shipped inside the package (``diffprop/cases/*.toml``; with their
    one-line descriptions: :func:`diffprop.cases.builtin_cases`)."""
    from diffprop.cases import builtin_cases

    return list(builtin_cases())


def builtin_case_path(name: str) -> Path:
    return Path(str(resources.files("diffprop.cases").joinpath(f"{name}.toml")))


def load_case(spec: str | Path) -> Case:
    """Load a case by built-in name (``uv120``) or by path to a TOML file."""
    path = Path(spec)
    if path.suffix.lower() == ".toml" or path.exists():
        if not path.is_file():
            raise CaseError(f"{spec}: case file not found")
    else:
        names = builtin_case_names()
        if str(spec) not in names:
            raise CaseError(
                f"{spec}: not a case file and not a built-in case (built-in: {', '.join(names)})"
            )
        path = builtin_case_path(str(spec))
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"{path.name}: not valid TOML: {exc}") from None
    return Case(path=path.resolve(), data=data)


def case_from_dict(data: dict, path: str | Path = "<memory>.toml") -> Case:
    """A case built in memory (tests, notebooks); relative paths resolve from ``path``'s folder."""
    return Case(path=Path(path).resolve(), data=data)


@dataclass
class Case:
    path: Path
    data: dict

    @property
    def name(self) -> str:
        return self.path.stem

    @property
    def file(self) -> str:
        return self.path.name

    def has(self, name: str) -> bool:
        return name in self.data

    def section(self, name: str) -> Section:
        if name not in self.data:
            raise CaseError(f"{self.file}: missing section [{name}]")
        value = self.data[name]
        if not isinstance(value, dict):
            raise CaseError(f"{self.file}: [{name}] must be a table")
        return Section(self, name, value)

    def check_sections(self, known: tuple[str, ...]) -> None:
        """Top-level keys that no command knows are errors."""
        for key in self.data:
            if key not in known:
                raise CaseError(
                    f"{self.file}: unknown section [{key}] (known: {', '.join(known)})"
                )

    def resolve(self, relative: str) -> Path:
        """A path given in the case, relative to the case file's folder."""
        p = Path(relative)
        return p if p.is_absolute() else (self.path.parent / p)


@dataclass
class Section:
    """One table of a case file; records which keys were read so ``finish`` can flag the rest."""

    case: Case
    name: str
    table: dict
    _used: set = field(default_factory=set)

    # ---- helpers -------------------------------------------------------------------------
    def _where(self, key: str) -> str:
        return f"{self.case.file}: {self.name}.{key}"

    def error(self, key: str, message: str) -> CaseError:
        return CaseError(f"{self._where(key)} {message}")

    def keys(self) -> list[str]:
        return list(self.table)

    def has(self, key: str) -> bool:
        return key in self.table

    def _get(self, key: str, default: Any) -> Any:
        self._used.add(key)
        if key in self.table:
            return self.table[key]
        if default is _MISSING:
            raise CaseError(f"{self.case.file}: [{self.name}] missing key '{key}'")
        return default

    # ---- typed getters -------------------------------------------------------------------
    def number(
        self,
        key: str,
        *,
        default: Any = _MISSING,
        gt: float | None = None,
        ge: float | None = None,
        lt: float | None = None,
        le: float | None = None,
    ) -> float:
        value = self._get(key, default)
        if value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(key, f"= {value!r} must be a number")
        value = float(value)
        _check_range(self._where(key), value, gt=gt, ge=ge, lt=lt, le=le)
        return value

    def integer(self, key: str, *, default: Any = _MISSING, ge: int | None = None,
                le: int | None = None) -> int:
        value = self._get(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, f"= {value!r} must be an integer")
        _check_range(self._where(key), float(value), ge=ge, le=le)
        return int(value)

    def choice(self, key: str, options: tuple[str, ...], *, default: Any = _MISSING) -> str:
        value = self._get(key, default)
        if value not in options:
            raise self.error(key, f"= {value!r} must be one of {', '.join(map(repr, options))}")
        return value

    def string(self, key: str, *, default: Any = _MISSING) -> str:
        value = self._get(key, default)
        if value is not None and not isinstance(value, str):
            raise self.error(key, f"= {value!r} must be a string")
        return value

    def number_or_choice(self, key: str, options: tuple[str, ...], *, default: Any = _MISSING,
                         **bounds) -> float | str:
        value = self._get(key, default)
        if isinstance(value, str):
            if value not in options:
                raise self.error(
                    key, f"= {value!r} must be a number or one of {', '.join(map(repr, options))}"
                )
            return value
        return self.number(key, default=default, **bounds)

    def int_pair(self, key: str, *, default: Any = _MISSING, ge: int = 1,
                 le: int = 10_000) -> tuple[int, int] | None:
        value = self._get(key, default)
        if value is None:
            return None
        if (not isinstance(value, (list, tuple)) or len(value) != 2
                or not all(isinstance(v, int) and not isinstance(v, bool) for v in value)):
            raise self.error(key, f"= {value!r} must be a pair of integers [a, b]")
        for v in value:
            _check_range(self._where(key), float(v), ge=ge, le=le)
        return int(value[0]), int(value[1])

    def path(self, key: str, *, default: Any = _MISSING, must_exist: bool = True) -> Path | None:
        value = self.string(key, default=default)
        if value is None:
            return None
        p = self.case.resolve(value)
        if must_exist and not p.is_file():
            raise self.error(key, f"= {value!r}: file not found ({p})")
        return p

    def sub(self, key: str, *, required: bool = True) -> Section | None:
        self._used.add(key)
        if key not in self.table:
            if required:
                raise CaseError(f"{self.case.file}: missing section [{self.name}.{key}]")
            return None
        value = self.table[key]
        if not isinstance(value, dict):
            raise self.error(key, "must be a table")
        return Section(self.case, f"{self.name}.{key}", value)

    def subsections(self) -> dict[str, Section]:
        """All nested tables (e.g. each condition under ``[conditions]``)."""
        out = {}
        for key, value in self.table.items():
            if isinstance(value, dict):
                self._used.add(key)
                out[key] = Section(self.case, f"{self.name}.{key}", value)
        return out

    def finish(self) -> None:
        """Raise for keys that were present but never read (unknown keys)."""
        unknown = [k for k in self.table if k not in self._used]
        if unknown:
            known = sorted(self._used)
            raise CaseError(
                f"{self.case.file}: [{self.name}] unknown key '{unknown[0]}'"
                + (f" (known: {', '.join(known)})" if known else "")
            )


def _check_range(where: str, value: float, *, gt=None, ge=None, lt=None, le=None) -> None:
    if math.isnan(value) or math.isinf(value):
        raise CaseError(f"{where} = {value} must be a finite number")
    lo = f"> {gt:g}" if gt is not None else (f">= {ge:g}" if ge is not None else "")
    hi = f"< {lt:g}" if lt is not None else (f"<= {le:g}" if le is not None else "")
    allowed = " and ".join(s for s in (lo, hi) if s)
    bad = (
        (gt is not None and not value > gt)
        or (ge is not None and not value >= ge)
        or (lt is not None and not value < lt)
        or (le is not None and not value <= le)
    )
    if bad:
        raise CaseError(f"{where} = {value:g} is out of range (allowed: {allowed})")
