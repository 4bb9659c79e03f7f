"""Unit-class profiles: how each layer turns into resistance, and how layers combine.

A profile (TOML or JSON, see ``rasters/profiles/README.md``) gives

* ``combine``: ``"additive"`` — the thesis' sum of costs in units of ``max_cost``
  (``cost = slope_deg + 30 * forest_density`` by default) — or ``"multiplicative"`` —
  Rybanský's speed coefficients ``c_i`` in 0..1, ``speed_factor = prod(c_i)``,
  ``cost = (1 - speed_factor) * max_cost``;
* a *response* per continuous layer (``[slope]`` in degrees, ``[forest]`` density 0..1):
  ``linear`` ``intercept + gain * x``, ``threshold`` steps ``[[x0, v0], [x1, v1], ...]``
  (``v_k`` from ``x_k`` on), or ``exponential`` ``intercept + scale * exp(rate * x)``;
  each may add ``no_go_at`` (``x`` at or above it is NO-GO for this class);
* an *effect* per feature class, ``[areas]`` (``--no-go`` inputs, and ``sea``) and
  ``[roads]`` (``--go`` inputs, by ``highway`` class), ``"*"`` for the rest:
  ``"no_go"``, ``"go"`` (roads only), ``"terrain"`` (ignored) or a number (a cost to add,
  or a coefficient to multiply; on a road it replaces the terrain's value);
* ``roads_cross``: NO-GO area classes a road still crosses (bridges, causeways).
"""

from __future__ import annotations

import json
import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from service.build.grid import BuildError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on 3.10 only
    import tomli as tomllib

NAME_PATTERN = re.compile(r"^[a-z0-9_-]+$")
COMBINES = ("additive", "multiplicative")
RESPONSE_KEYS = {
    "linear": {"intercept", "gain"},
    "threshold": {"steps"},
    "exponential": {"intercept", "scale", "rate"},
}
AREA_EFFECTS = ("no_go", "terrain")
ROAD_EFFECTS = ("go", "terrain")
TOP_KEYS = {
    "name",
    "description",
    "combine",
    "max_cost",
    "slope",
    "forest",
    "areas",
    "roads",
    "roads_cross",
}
DEFAULT_ROADS_CROSS = ("water", "wetland", "sea")

Effect = str | float


@dataclass(frozen=True)
class Response:
    """``x`` (slope degrees or forest density) -> a cost or a speed coefficient."""

    kind: str = "linear"
    intercept: float = 0.0
    gain: float = 1.0
    scale: float = 1.0
    rate: float = 0.0
    steps: tuple[tuple[float, float], ...] = ()
    no_go_at: float | None = None

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """The response of every cell of ``x`` (float64; NaN stays NaN)."""
        x = np.asarray(x, dtype=np.float64)
        if self.kind == "linear":
            return self.intercept + self.gain * x
        if self.kind == "exponential":
            with np.errstate(over="ignore"):
                return self.intercept + self.scale * np.exp(self.rate * x)
        starts = np.array([s[0] for s in self.steps])
        values = np.array([s[1] for s in self.steps])
        index = np.clip(np.searchsorted(starts, x, side="right") - 1, 0, len(values) - 1)
        return np.where(np.isnan(x), np.nan, values[index])

    def no_go(self, x: np.ndarray) -> np.ndarray | None:
        """Cells where ``x >= no_go_at`` (None when the response has no such limit)."""
        return None if self.no_go_at is None else np.asarray(x) >= self.no_go_at

    def describe(self) -> str:
        if self.kind == "linear":
            text = f"{self.intercept:g}{self.gain:+g}*x"
        elif self.kind == "exponential":
            text = f"{self.intercept:g}{self.scale:+g}*exp({self.rate:g}*x)"
        else:
            text = "steps " + ",".join(f"{a:g}:{b:g}" for a, b in self.steps)
        return text + ("" if self.no_go_at is None else f", NO-GO x>={self.no_go_at:g}")


@dataclass(frozen=True)
class Profile:
    """A unit class: responses, effects and the combination rule."""

    name: str
    combine: str = "additive"
    max_cost: int = 90
    description: str = ""
    slope: Response = field(default_factory=Response)
    forest: Response = field(default_factory=lambda: Response(gain=30.0))
    areas: dict[str, Effect] = field(default_factory=lambda: {"*": "no_go"})
    roads: dict[str, Effect] = field(default_factory=lambda: {"*": "go"})
    roads_cross: tuple[str, ...] = DEFAULT_ROADS_CROSS
    source: str = "built-in"

    @property
    def additive(self) -> bool:
        return self.combine == "additive"

    def area_effect(self, name: str) -> Effect:
        return self.areas.get(name, self.areas.get("*", "no_go"))

    def road_effect(self, name: str) -> Effect:
        return self.roads.get(name, self.roads.get("*", "go"))

    def describe(self) -> str:
        """One line for the ``COSTRASTERKIT_RECIPE`` tag."""
        effects = lambda table: ",".join(f"{k}={v}" for k, v in sorted(table.items()))  # noqa: E731
        return (
            f"profile {self.name} ({self.combine}): slope {self.slope.describe()}; "
            f"forest {self.forest.describe()}; areas {effects(self.areas)}; "
            f"roads {effects(self.roads)}; roads cross {','.join(self.roads_cross) or 'none'}; "
            f"max_cost {self.max_cost}"
        )


#: The thesis recipe: ``cost = slope_deg + 30 * forest_density``; areas NO-GO; roads GO.
THESIS = Profile(name="thesis", description="the thesis' generic unit (additive)")

_MULTIPLICATIVE_DEFAULTS = {
    "slope": Response(intercept=1.0, gain=-1 / 90),
    "forest": Response(intercept=1.0, gain=-1 / 3),
}


def load_profile(path: str | Path) -> Profile:
    """Read a profile file (``.toml`` or ``.json``); a :class:`BuildError` naming it if bad."""
    path = Path(path)
    where = f"profile {path}"
    if not path.is_file():
        raise BuildError(f"{where}: file not found; pass --profile with a .toml or .json file")
    try:
        if path.suffix.lower() == ".toml":
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        elif path.suffix.lower() == ".json":
            data = json.loads(path.read_text(encoding="utf-8"))
        else:
            raise BuildError(f"{where}: unknown format {path.suffix!r}; use .toml or .json")
    except (OSError, UnicodeDecodeError, ValueError) as exc:  # TOMLDecodeError is a ValueError
        raise BuildError(f"{where}: cannot be parsed ({exc})") from exc
    return parse_profile(data, default_name=path.stem, where=where, source=path.name)


def parse_profile(data: object, default_name: str, where: str, source: str = "") -> Profile:
    """A :class:`Profile` from the mapping of a profile file (strict: unknown keys refused)."""
    if not isinstance(data, dict):
        raise BuildError(f"{where}: expected a table of settings, got {type(data).__name__}")
    _no_unknown(data, TOP_KEYS, where)
    name = data.get("name", default_name)
    if not isinstance(name, str) or not NAME_PATTERN.match(name):
        raise BuildError(f"{where}: name {name!r} must be lower-case letters, digits, '_' or '-'")
    combine = data.get("combine", "additive")
    if combine not in COMBINES:
        raise BuildError(f"{where}: combine {combine!r} must be one of {', '.join(COMBINES)}")
    max_cost = data.get("max_cost", 90)
    if isinstance(max_cost, bool) or not isinstance(max_cost, int) or not 1 <= max_cost <= 255:
        raise BuildError(f"{where}: max_cost {max_cost!r} must be an integer in 1..255")
    multiplicative = combine == "multiplicative"
    defaults = (
        _MULTIPLICATIVE_DEFAULTS
        if multiplicative
        else {"slope": Response(), "forest": Response(gain=30.0)}
    )
    responses = {
        layer: _response(data[layer], f"{where} [{layer}]") if layer in data else defaults[layer]
        for layer in ("slope", "forest")
    }
    areas = _effects(data.get("areas", {}), AREA_EFFECTS, multiplicative, f"{where} [areas]")
    roads = _effects(data.get("roads", {}), ROAD_EFFECTS, multiplicative, f"{where} [roads]")
    cross = data.get("roads_cross", list(DEFAULT_ROADS_CROSS))
    if not isinstance(cross, list) or not all(isinstance(c, str) for c in cross):
        raise BuildError(f"{where}: roads_cross must be a list of area class names")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise BuildError(f"{where}: description must be a string")
    return Profile(
        name=name,
        combine=combine,
        max_cost=max_cost,
        description=description,
        slope=responses["slope"],
        forest=responses["forest"],
        areas={"*": "no_go", **areas},
        roads={"*": "go", **roads},
        roads_cross=tuple(cross),
        source=source,
    )


def _no_unknown(table: dict, allowed: set[str], where: str) -> None:
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise BuildError(f"{where}: unknown keys {unknown}; expected some of {sorted(allowed)}")


def _number(value: object, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise BuildError(f"{where}: {value!r} is not a finite number")
    return float(value)


def _response(table: object, where: str) -> Response:
    if not isinstance(table, dict):
        raise BuildError(f"{where}: expected a table with response = linear|threshold|exponential")
    kind = table.get("response", "linear")
    if kind not in RESPONSE_KEYS:
        raise BuildError(f"{where}: response {kind!r} must be one of {', '.join(RESPONSE_KEYS)}")
    _no_unknown(table, RESPONSE_KEYS[kind] | {"response", "no_go_at"}, where)
    values: dict[str, Any] = {
        k: _number(table[k], f"{where} {k}")
        for k in ("intercept", "gain", "scale", "rate", "no_go_at")
        if k in table
    }
    if kind == "linear":
        values.setdefault("gain", 1.0)
    if kind == "threshold":
        steps = table.get("steps")
        if (
            not isinstance(steps, list)
            or not steps
            or not all(isinstance(s, list) and len(s) == 2 for s in steps)
        ):
            raise BuildError(f"{where}: steps must be a non-empty list of [x, value] pairs")
        pairs = tuple(
            (_number(a, f"{where} steps"), _number(b, f"{where} steps")) for a, b in steps
        )
        if any(b[0] <= a[0] for a, b in zip(pairs, pairs[1:])):
            raise BuildError(f"{where}: step x values must increase, got {[p[0] for p in pairs]}")
        return Response(kind=kind, steps=pairs, **values)
    return Response(kind=kind, **values)


def _effects(table: object, words: tuple[str, ...], multiplicative: bool, where: str) -> dict:
    if not isinstance(table, dict):
        raise BuildError(f"{where}: expected a table of class = effect")
    effects: dict[str, Effect] = {}
    for name, value in table.items():
        if isinstance(value, str):
            if value not in words:
                raise BuildError(
                    f"{where} {name}: {value!r} must be one of {', '.join(words)} or a number"
                )
            effects[name] = value
            continue
        number = _number(value, f"{where} {name}")
        if multiplicative and not 0 <= number <= 1:
            raise BuildError(f"{where} {name}: a speed coefficient must be in 0..1, got {number:g}")
        if not multiplicative and number < 0:
            raise BuildError(f"{where} {name}: an added cost must be >= 0, got {number:g}")
        effects[name] = number
    return effects
