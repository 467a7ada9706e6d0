"""Scenes: the physical parameters, the initial shape and the flow protocol that both solvers run.

Everything here is nondimensional (docs/model.md section 1): lengths in R, the radius of the
circle of equal area, time in tau = eta_out R^3 / kappa, tension in kappa / R^2.
`SIParameters` converts the thesis's dimensional inputs to (chi, lambda, Theta) and back.

A `Scene` is frozen and carries only physics (what is modelled); numerical choices (method,
dt, what to save) are arguments of `modes.simulate` and of `ibcheck.simulate`.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from modes import geometry
from modes.flows import (  # noqa: F401  (re-exported: scenes are built from these)
    FLOWS,
    Custom,
    FlowProtocol,
    Periodic,
    Reversal,
    Steady,
    ThresholdReversal,
    _check_finite,
    _check_positive,
)
from modes.osmosis import LAWS, OsmoticLaw

K_BOLTZMANN = 1.380649e-23  # J/K


def _check_real(name: str, value: Any) -> float:
    """A real number (int or float, not bool, not a string): TypeError naming `name` otherwise."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a number, got {type(value).__name__} {value!r}")
    return float(value)


def _is_integer(value: Any) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool | np.bool_)


def _check_bool(name: str, value: Any) -> bool:
    if not isinstance(value, bool | np.bool_):
        raise TypeError(f"{name} must be true or false (a boolean), got {value!r}")
    return bool(value)


def _build(cls: type, d: dict[str, Any], where: str) -> Any:
    """cls(**d) for a table of a scene file: unknown keys are refused with the list of valid
    ones and values are checked against the field's annotation (float, int, bool, str,
    optional), so that a typo or `noise = "false"` fails with one line naming the key."""
    fields_ = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(d) - set(fields_))
    if unknown:
        raise ValueError(f"unknown key(s) {unknown} in {where}; valid keys: {sorted(fields_)}")
    for k, v in d.items():
        ann = str(fields_[k].type).replace(" ", "")
        opt = ann.endswith("|None")
        base = ann.removesuffix("|None")
        key = f"{where}.{k}"
        if v is None and opt:
            continue
        if base == "float":
            _check_real(key, v)
        elif base == "int" and not _is_integer(v):
            raise TypeError(f"{key} must be an integer, got {v!r}")
        elif base == "bool":
            _check_bool(key, v)
        elif base == "str" and not isinstance(v, str):
            raise TypeError(f"{key} must be a string, got {v!r}")
    return cls(**d)


# --------------------------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ModelParams:
    """Nondimensional model parameters (docs/model.md section 1).

    lam:
        Viscosity ratio eta_in / eta_out (>= 0). In 2D linear theory it enters as (1 + lam).
    theta:
        Thermal energy Theta = kT_2D R / kappa (>= 0); used only when the scene has noise on.
    tension:
        None (default): sigma_hat is the Lagrange multiplier of the length constraint, set at
        every instant (docs/model.md section 4). A number: sigma_hat is held fixed and the
        length is *not* conserved -- the linear, exactly solvable problem used to measure the
        order of every scheme.
    psi:
        Permeability psi_hat0 = eta_out psi / R0 (>= 0; docs/model.md 6, docs/permeable.md).
        0 (default): impermeable, the scene runs on the impermeable kernel. > 0: R(t) shrinks
        or grows by permeation (modes.permeable), in units of the initial R0, tau0.
    mobility:
        Permeable mobility (docs/permeable.md 2): "exact" (default; the linear Stokes solution
        with inextensibility kept, docs/model.md 6, and its flow forcing chi_psi) or
        "additive" (the thesis's (beta_m + psi_hat) E_m with forcing chi, eqs. 5.19-5.20).
    """

    lam: float = 1.0
    theta: float = 0.0
    tension: float | None = None
    psi: float = 0.0
    mobility: str = "exact"

    def __post_init__(self) -> None:
        for name in ("lam", "theta", "psi") + (("tension",) if self.tension is not None else ()):
            _check_real(name, getattr(self, name))
        if _check_finite("lam", self.lam) < 0.0:
            raise ValueError(f"lam (viscosity ratio) must be >= 0, got {self.lam!r}")
        if _check_finite("theta", self.theta) < 0.0:
            raise ValueError(f"theta (thermal energy) must be >= 0, got {self.theta!r}")
        if self.tension is not None:
            _check_finite("tension", self.tension)
        if _check_finite("psi", self.psi) < 0.0:
            raise ValueError(f"psi (permeability psi_hat0) must be >= 0, got {self.psi!r}")
        if self.mobility not in ("exact", "additive"):
            raise ValueError(f"mobility must be 'exact' or 'additive', got {self.mobility!r}")


@dataclass(frozen=True)
class SIParameters:
    """Dimensional inputs as printed in the thesis, converted to the model's groups.

    kappa [J], eta_out and eta_in [Pa s], radius [m] (of the circle of equal area),
    strain_rate [1/s] (u = strain_rate (x, -y)), temperature [K], L_d [m] (the thesis's 2D
    thermal scale, kT_2D = kB T / L_d, eq. 2.14). Conversions: docs/model.md section 1.
    """

    kappa: float = 1e-19
    eta_out: float = 1e-3
    eta_in: float | None = None
    radius: float = math.sqrt(1.0053e-9 / math.pi)
    strain_rate: float = 4.0
    temperature: float = 293.0
    L_d: float = 4e-4

    def __post_init__(self) -> None:
        for name in ("kappa", "eta_out", "radius", "temperature", "L_d", "strain_rate"):
            _check_real(f"si.{name}", getattr(self, name))
        for name in ("kappa", "eta_out", "radius", "temperature", "L_d"):
            _check_positive(name, getattr(self, name))
        _check_finite("strain_rate", self.strain_rate)
        if self.eta_in is not None:
            _check_positive("eta_in", self.eta_in)

    @classmethod
    def from_area(cls, area: float, **kw: Any) -> SIParameters:
        """Radius of the circle of equal area, R = sqrt(A / pi)."""
        return cls(radius=math.sqrt(_check_positive("area", area) / math.pi), **kw)

    @property
    def lam(self) -> float:
        return 1.0 if self.eta_in is None else self.eta_in / self.eta_out

    @property
    def tau(self) -> float:
        """Bending time tau = eta_out R^3 / kappa [s] (docs/model.md 1; thesis after eq. 3.27)."""
        return self.eta_out * self.radius**3 / self.kappa

    @property
    def kT2d(self) -> float:
        """2D thermal energy per unit length kB T / L_d [J/m] (thesis eq. 2.14)."""
        return K_BOLTZMANN * self.temperature / self.L_d

    @property
    def chi(self) -> float:
        """chi = sqrt(2 pi) gamma_dot tau / (1 + lambda) (docs/model.md section 3)."""
        return math.sqrt(2.0 * math.pi) * self.strain_rate * self.tau / (1.0 + self.lam)

    @property
    def theta(self) -> float:
        """Theta = kB T R / (kappa L_d) (docs/model.md section 1)."""
        return self.kT2d * self.radius / self.kappa

    def to_model(self, tension: float | None = None) -> ModelParams:
        return ModelParams(lam=self.lam, theta=self.theta, tension=tension)

    @classmethod
    def from_model(
        cls,
        chi: float,
        lam: float = 1.0,
        theta: float = 0.0,
        *,
        kappa: float = 1e-19,
        eta_out: float = 1e-3,
        radius: float = math.sqrt(1.0053e-9 / math.pi),
        L_d: float = 4e-4,
    ) -> SIParameters:
        """Invert `chi` and `theta` for strain rate and temperature at given kappa, eta, R, L_d."""
        tau = eta_out * radius**3 / kappa
        strain_rate = chi * (1.0 + lam) / (math.sqrt(2.0 * math.pi) * tau)
        temperature = theta * kappa * L_d / (K_BOLTZMANN * radius)
        if temperature <= 0.0:
            temperature = 1e-300  # a zero temperature is a noiseless scene
        return cls(
            kappa=kappa,
            eta_out=eta_out,
            eta_in=lam * eta_out,
            radius=radius,
            strain_rate=strain_rate,
            temperature=temperature,
            L_d=L_d,
        )

    def seconds(self, t_hat: float | np.ndarray) -> float | np.ndarray:
        return t_hat * self.tau

    def nondim_time(self, t_seconds: float | np.ndarray) -> float | np.ndarray:
        return t_seconds / self.tau


# --------------------------------------------------------------------------------------------
# Initial shapes
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class InitialShape:
    """Base of the initial shapes. Its fields are keyword-only, so that a shape's physical
    argument comes first: `Ellipse(0.8)` is the 0.8 ellipse, `ExcessInP2(0.06)` holds
    Delta = 0.06 (tests/test_bad_inputs.py). `seed_amplitude` adds, to every mode m = 2..M, a
    complex number of that modulus and a random phase drawn from `seed_rng` (the default 0 adds
    nothing: a deterministic run then only grows modes the shape already has -- for an ellipse
    the even ones). The total is then rescaled to keep the shape's excess length."""

    seed_amplitude: float = 0.0
    seed_rng: int = 0

    def __post_init__(self) -> None:
        a = _check_real("seed_amplitude", self.seed_amplitude)
        if not math.isfinite(a) or a < 0:
            raise ValueError(f"seed_amplitude must be a finite number >= 0, got {a!r}")
        if not _is_integer(self.seed_rng):
            raise TypeError(f"seed_rng must be an integer, got {self.seed_rng!r}")

    def base_modes(self, M: int, params: ModelParams, rng: np.random.Generator) -> np.ndarray:
        raise NotImplementedError

    def modes(
        self, M: int, params: ModelParams, rng: np.random.Generator | None = None
    ) -> np.ndarray:
        """Complex p_m for m = 2..M (array of length M - 1)."""
        rng = np.random.default_rng(self.seed_rng) if rng is None else rng
        p = np.asarray(self.base_modes(M, params, rng), dtype=np.complex128)
        if p.shape != (M - 1,):
            raise ValueError(f"initial shape gave {p.shape} modes, expected ({M - 1},)")
        if not np.all(np.isfinite(p)):
            raise ValueError("initial modes must be finite (got NaN or inf)")
        if self.seed_amplitude < 0:
            raise ValueError(f"seed_amplitude must be >= 0, got {self.seed_amplitude}")
        if self.seed_amplitude > 0:
            d0 = geometry.excess_length(p)
            phase = np.random.default_rng(self.seed_rng).uniform(0, 2 * np.pi, M - 1)
            p = p + self.seed_amplitude * np.exp(1j * phase)
            p *= math.sqrt(d0 / geometry.excess_length(p))
        return p


@dataclass(frozen=True)
class Ellipse(InitialShape):
    """Ellipse with semi-axes a (along x) and b = axis_ratio * a, equal-area radius 1.
    Modes are the exact Fourier coefficients of r(phi) (docs/model.md section 2)."""

    axis_ratio: float = 0.8
    angle: float = 0.0  # orientation of the major axis, radians from x

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_real("angle", self.angle)
        _check_finite("angle", self.angle)
        r = _check_finite("axis_ratio", _check_real("axis_ratio", self.axis_ratio))
        if not 0.0 < r <= 1.0:
            raise ValueError(f"axis_ratio must be in (0, 1], got {r}")

    def base_modes(self, M: int, params: ModelParams, rng: np.random.Generator) -> np.ndarray:
        p = geometry.ellipse_modes(self.axis_ratio, M)
        m = np.arange(2, M + 1)
        return p * np.exp(-1j * m * self.angle)


@dataclass(frozen=True)
class ExcessInP2(InitialShape):
    """All the excess length Delta in p_2: |p_2| = sqrt(Delta / 3) at angle `angle`."""

    delta: float = 0.0587
    angle: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_positive("delta (excess length)", _check_real("delta", self.delta))
        _check_finite("angle", _check_real("angle", self.angle))

    def base_modes(self, M: int, params: ModelParams, rng: np.random.Generator) -> np.ndarray:
        p = np.zeros(M - 1, dtype=np.complex128)
        p[0] = math.sqrt(self.delta / 3.0) * np.exp(-2j * self.angle)
        return p


@dataclass(frozen=True)
class Equilibrium(InitialShape):
    """A sample of the thermal equilibrium at excess length `delta`: independent complex
    Gaussians with <|p_m|^2> = Theta / E_m(sigma_bar), sigma_bar from the mean-field equation
    (docs/model.md section 5), rescaled to hold exactly `delta`."""

    delta: float = 0.0587

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_positive("delta (excess length)", _check_real("delta", self.delta))

    def base_modes(self, M: int, params: ModelParams, rng: np.random.Generator) -> np.ndarray:
        from modes import noise

        theta = params.theta if params.theta > 0 else 1e-3
        var = noise.equilibrium_variance(M, self.delta, theta)
        z = (rng.standard_normal(M - 1) + 1j * rng.standard_normal(M - 1)) * np.sqrt(var / 2)
        return z * math.sqrt(self.delta / geometry.excess_length(z))


@dataclass(frozen=True)
class FromArray(InitialShape):
    """Any user array of complex p_m, m = 2..M (length M - 1). Stored as a tuple."""

    values: tuple[complex, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        super().__post_init__()
        arr = np.asarray(self.values, dtype=np.complex128)
        if arr.ndim != 1 or arr.size < 2:
            raise ValueError("values must be a 1D sequence of p_m for m = 2..M (M >= 3)")
        if not np.all(np.isfinite(arr)):
            raise ValueError("values (initial modes) contain NaN or inf")
        object.__setattr__(self, "values", tuple(complex(v) for v in arr))

    def base_modes(self, M: int, params: ModelParams, rng: np.random.Generator) -> np.ndarray:
        arr = np.asarray(self.values, dtype=np.complex128)
        if arr.size != M - 1:
            raise ValueError(f"values has {arr.size} modes but the scene has M - 1 = {M - 1}")
        return arr


SHAPES: dict[str, type[InitialShape]] = {
    "ellipse": Ellipse,
    "p2": ExcessInP2,
    "equilibrium": Equilibrium,
    "array": FromArray,
}


# --------------------------------------------------------------------------------------------
# Scene
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Scene:
    """What is modelled: parameters, number of modes, initial shape, flow protocol, noise.

    M: highest mode kept (modes 2..M are integrated; m = 1 is a translation and m = 0 is set by
    the area, docs/model.md section 2). noise: thermal noise of strength params.theta on/off.
    """

    params: ModelParams = field(default_factory=ModelParams)
    shape: InitialShape = field(default_factory=Ellipse)
    flow: FlowProtocol = field(default_factory=Steady)
    M: int = 32
    t_end: float = 1.0
    noise: bool = False
    name: str = "scene"
    osmosis: OsmoticLaw | None = None  # Pi(t) law of a permeable scene (modes/osmosis.py)

    def __post_init__(self) -> None:
        if not isinstance(self.params, ModelParams):
            raise TypeError(f"params must be a modes.ModelParams, got {self.params!r}")
        if not isinstance(self.shape, InitialShape):
            raise TypeError(f"shape must be a modes initial shape (Ellipse, ...), got "
                            f"{self.shape!r}")  # fmt: skip
        if not isinstance(self.flow, FlowProtocol):
            raise TypeError(f"flow must be a modes flow protocol (Steady, ...), got {self.flow!r}")
        if not _is_integer(self.M) and not (isinstance(self.M, float) and self.M.is_integer()):
            raise TypeError(f"M (number of modes) must be an integer >= 3, got {self.M!r}")
        if self.M < 3:
            raise ValueError(f"M (number of modes) must be an integer >= 3, got {self.M!r}")
        object.__setattr__(self, "M", int(self.M))
        _check_positive("t_end", _check_real("t_end", self.t_end))
        _check_bool("noise", self.noise)
        if not isinstance(self.name, str):
            raise TypeError(f"name must be a string, got {self.name!r}")
        if self.noise and self.params.theta <= 0:
            raise ValueError("noise=True needs params.theta > 0")
        if self.osmosis is not None and not isinstance(self.osmosis, OsmoticLaw):
            raise ValueError(f"osmosis must be a modes.osmosis law or None, got {self.osmosis!r}")

    @property
    def permeable(self) -> bool:
        """True when params.psi > 0: modes.simulate then runs modes.permeable."""
        return self.params.psi > 0.0

    @property
    def m(self) -> np.ndarray:
        return np.arange(2, self.M + 1)

    def initial_modes(self) -> np.ndarray:
        return self.shape.modes(self.M, self.params)

    def replace(self, **changes: Any) -> Scene:
        """A copy of the scene with some keys changed (the scene is frozen).

        Keys are the keys of a scene file (docs/scene_file.md): a top-level field by name
        (``M=64``, ``t_end=0.01``, ``noise=False``, ``name=...``, or a whole object
        ``flow=Steady(chi=50)``), and a field of a table by its dotted path, passed with
        ``**``::

            scene.replace(**{"flow.chi": 300, "params.lam": 2.0, "shape.seed_amplitude": 1e-6})

        The dotted paths are the ones of ``modes run --set flow.chi=300`` and of the axes of
        ``modes sweep`` (docs/sweeps.md), so all three give the same scene. ``"flow.kind"`` /
        ``"shape.kind"`` switch the protocol or shape (``"flow.kind": "steady"``); the fields
        the new kind shares with the old one (chi, seed_amplitude, ...) are kept. Changes are
        validated as at construction: an unknown key or field raises ValueError naming the
        admissible ones.
        """
        return _replace_dotted(self, changes)

    # ---- serialization (TOML in, JSON out; no pickle) --------------------------------------
    def to_dict(self) -> dict[str, Any]:
        shape = asdict(self.shape)
        shape["kind"] = _kind_of(self.shape, SHAPES)
        if "values" in shape:
            arr = np.asarray(self.shape.values)  # type: ignore[attr-defined]
            shape["values"] = {"re": arr.real.tolist(), "im": arr.imag.tolist()}
        if isinstance(self.flow, Custom):
            flow: dict[str, Any] = {"kind": "custom", "repr": repr(self.flow.func)}
        else:
            flow = {k: v for k, v in asdict(self.flow).items() if k != "code"}
            flow["kind"] = _kind_of(self.flow, FLOWS)
        return {
            "name": self.name,
            "M": self.M,
            "t_end": self.t_end,
            "noise": self.noise,
            "params": asdict(self.params),
            "shape": shape,
            "flow": flow,
            **({"osmosis": self.osmosis.to_dict()} if self.osmosis is not None else {}),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Scene:
        """From the dict of a scene file (the format of `to_dict`). Every table is checked
        before anything is built: unknown keys are refused with the valid ones listed, and
        values must have the field's type (a number, a boolean, ...)."""
        if not isinstance(d, dict):
            raise TypeError(f"a scene must be a table (dict), got {type(d).__name__}")
        d = dict(d)
        known = {"name", "M", "t_end", "noise", "params", "shape", "flow", "osmosis"}
        unknown = set(d) - known
        if unknown:
            raise ValueError(f"unknown scene keys {sorted(unknown)}; known: {sorted(known)}")
        tables = {}
        for key in ("params", "shape", "flow", "osmosis"):
            if key in d and not isinstance(d[key], dict):
                raise TypeError(f"[{key}] must be a table, got {d[key]!r}")
        params = _build(ModelParams, dict(d.pop("params", {})), "[params]")
        shape_d = dict(d.pop("shape", {"kind": "ellipse"}))
        kind = shape_d.pop("kind", "ellipse")
        if kind not in SHAPES:
            raise ValueError(f"unknown shape kind {kind!r}; choose from {sorted(SHAPES)}")
        if kind == "array" and isinstance(shape_d.get("values"), dict):
            v = shape_d["values"]
            shape_d["values"] = tuple(np.asarray(v["re"]) + 1j * np.asarray(v["im"]))
        tables["shape"] = _build(SHAPES[kind], shape_d, f"[shape] (kind {kind!r})")
        flow_d = dict(d.pop("flow", {"kind": "steady"}))
        fkind = flow_d.pop("kind", "steady")
        if fkind not in FLOWS:
            raise ValueError(f"unknown flow kind {fkind!r}; choose from {sorted(FLOWS)}")
        tables["flow"] = _build(FLOWS[fkind], flow_d, f"[flow] (kind {fkind!r})")
        osmosis = None
        if "osmosis" in d:
            osm_d = dict(d.pop("osmosis"))
            okind = osm_d.pop("kind", "exponential")
            if okind not in LAWS:
                raise ValueError(f"unknown osmosis kind {okind!r}; choose from {sorted(LAWS)}")
            osmosis = _build(LAWS[okind], osm_d, f"[osmosis] (kind {okind!r})")
        return cls(params=params, osmosis=osmosis, **tables, **d)

    @classmethod
    def from_toml(cls, path: str) -> Scene:
        """Read a scene file (TOML; the scene at the top level or under [scene]; SI input
        under [si], see `resolve_si`). A missing file, a directory or bad TOML is a
        ValueError naming the path."""

        d = read_toml(path, "scene file")
        d = d.get("scene", d)
        if not d:  # an empty file is a mistake, not a request for the default scene
            raise ValueError(f"scene file {str(path)!r} is empty (no keys; docs/scene_file.md)")
        return cls.from_dict(resolve_si(dict(d)))


def read_toml(path: str | Path, what: str = "file") -> dict[str, Any]:
    """Parse a TOML file; ValueError with one line for a missing file, a directory, an
    unreadable file or invalid TOML (the CLIs print it and exit with status 2)."""
    import tomllib

    p = Path(path)
    if not p.exists():
        raise ValueError(f"{what} {str(path)!r} does not exist")
    if p.is_dir():
        raise ValueError(f"{what} {str(path)!r} is a directory, not a TOML file")
    try:
        with open(p, "rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{what} {str(path)!r} is not valid TOML: {e}") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"{what} {str(path)!r} cannot be read: {e}") from None


def resolve_si(d: dict[str, Any]) -> dict[str, Any]:
    """Replace the [si] table of a scene dict (dimensional input as printed in the thesis) by
    model units (docs/model.md 1): lam, theta into [params] and chi into [flow] unless given
    there; flow.t0_seconds -> flow.t0 and t_end_seconds -> t_end via tau. The one conversion
    used by `Scene.from_toml` and by sweeps (modes.sweep). Returns a new dict."""
    if "si" not in d:
        return d
    d = dict(d)
    si_d = d.pop("si")
    if not isinstance(si_d, dict):
        raise TypeError(f"[si] must be a table, got {si_d!r}")
    si = _build(SIParameters, dict(si_d), "[si]")
    params = dict(d.get("params", {}))
    params.setdefault("lam", si.lam)
    params.setdefault("theta", si.theta)
    d["params"] = params
    flow = dict(d.get("flow", {"kind": "steady"}))
    flow.setdefault("chi", si.chi)
    if "t0_seconds" in flow:
        flow["t0"] = float(si.nondim_time(_check_real("flow.t0_seconds", flow.pop("t0_seconds"))))
    d["flow"] = flow
    if "t_end_seconds" in d:
        d["t_end"] = float(si.nondim_time(_check_real("t_end_seconds", d.pop("t_end_seconds"))))
    return d


def _kind_of(obj: object, table: dict[str, type]) -> str:
    for k, v in table.items():
        if type(obj) is v:
            return k
    return type(obj).__name__


#: short names people try for a dotted key; `Scene.replace` names the dotted key in its error
#: (modes.sweep accepts these as sweep-axis aliases)
PATH_ALIASES = {
    "chi": "flow.chi",
    "lambda": "params.lam",
    "lam": "params.lam",
    "Theta": "params.theta",
    "theta": "params.theta",
    "Delta": "shape.delta",
    "delta": "shape.delta",
    "C_h": "flow.threshold",
    "threshold": "flow.threshold",
    "psi": "params.psi",
    "Pi0": "osmosis.Pi0",
}


def _init_names(obj_or_cls: Any) -> list[str]:
    import dataclasses

    return [f.name for f in dataclasses.fields(obj_or_cls) if f.init]


def _replace_dotted(scene: Scene, changes: dict[str, Any]) -> Scene:
    """Scene.replace: top-level fields and dotted "table.field" keys (docs/scene_file.md)."""
    from modes.osmosis import LAWS

    kinds: dict[str, dict[str, type]] = {"shape": SHAPES, "flow": FLOWS, "osmosis": LAWS}
    top_fields = _init_names(Scene)
    top: dict[str, Any] = {}
    nested: dict[str, dict[str, Any]] = {}
    for key, value in changes.items():
        head, dot, rest = key.partition(".")
        if not dot:
            if key not in top_fields:
                hint = PATH_ALIASES.get(key)
                raise ValueError(
                    f"Scene has no key {key!r}"
                    + (f"; did you mean {hint!r} (scene.replace(**{{{hint!r}: ...}}))?" if hint
                       else f"; top-level keys: {top_fields}, or a dotted 'table.field'")
                )  # fmt: skip
            top[key] = value
            continue
        if head not in ("params", "shape", "flow", "osmosis") or not rest or "." in rest:
            raise ValueError(
                f"unknown scene key {key!r}: dotted keys are params.X, shape.X, flow.X or "
                "osmosis.X (docs/scene_file.md)"
            )
        if head in top:
            raise ValueError(f"give {head!r} either whole or as dotted keys, not both")
        nested.setdefault(head, {})[rest] = value
    for head, sub in nested.items():
        old = getattr(scene, head)
        if head == "params":
            known = _init_names(ModelParams)
            bad = sorted(set(sub) - set(known))
            if bad:
                raise ValueError(f"params has no field {bad[0]!r}; fields: {known}")
            top[head] = replace(old, **sub)
            continue
        table = kinds[head]
        if "kind" in sub:
            kind = sub.pop("kind")
            if kind not in table:
                raise ValueError(f"unknown {head}.kind {kind!r}; choose from {sorted(table)}")
            cls = table[kind]
        elif old is None:
            raise ValueError(f"the scene has no {head}; set {head}.kind first")
        else:
            cls = type(old)
        if head == "flow" and cls is Custom:
            raise ValueError("a Custom flow takes a callable: pass flow=Custom(func) whole")
        known = _init_names(cls)
        bad = sorted(set(sub) - set(known))
        if bad:
            kname = next((k for k, v in table.items() if v is cls), cls.__name__)
            raise ValueError(f"{head} kind {kname!r} has no field {bad[0]!r}; fields: {known}")
        kept = {} if old is None else {k: getattr(old, k) for k in _init_names(old) if k in known}
        top[head] = cls(**{**kept, **sub})
    return replace(scene, **top)


def thesis_scene(noise: bool = True, M: int = 96) -> Scene:
    """The thesis's quasi-circular scene as printed (section 3.2.2): kappa = 1e-19 J,
    eta = 1e-3 Pa s, A = 1.0053e-9 m^2, T = 293 K, L_d = 4e-4 m, strain rate S = 4 1/s,
    reversed at t' = S t = 1 (t = 0.25 s), axis ratio 0.8. In model units (docs/model.md 1):
    tau = 57.2 s, chi = 287, Theta = 1.81e-3, t0 = 4.37e-3 tau."""
    si = SIParameters()
    t0 = float(si.nondim_time(0.25))
    return Scene(
        params=si.to_model(),
        shape=Ellipse(axis_ratio=0.8),
        flow=Reversal(chi=si.chi, t0=t0),
        M=M,
        t_end=t0 + 0.004,
        noise=noise,
        name="thesis quasi-circular: axis ratio 0.8, S = 4 1/s, one reversal",
    )


def default_scene() -> Scene:
    """The demo scene: the thesis's quasi-circular vesicle (axis ratio 0.8) in its printed
    flow (chi = 287), reversed once at t' = 1, with thermal noise (Theta = 1.81e-3). After the
    reversal the tension drops to about -4000, the unstable band reaches m = 63 and the
    noise-seeded wrinkles peak near m = 20 (docs/model.md 4). Without noise the linear model
    has nothing to amplify: the steady flow before the reversal damps every mode but p_2 to
    round-off (see docs/model.md 4)."""
    return thesis_scene(noise=True, M=96).replace(name="demo: " + thesis_scene().name)
