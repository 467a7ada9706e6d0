"""Registry of time-steppers (docs/model.md section 7). Every scheme declares its order.

`order` is the deterministic order of accuracy (None for adaptive scipy solvers, whose error
is set by rtol). `strong_order` is the strong order on additive noise (the known-solution test
problem) for stochastic schemes. `stability` is the stability interval of an explicit scheme on
the negative real axis, dt * rate < stability; None for schemes stable for any dt on the
linear part. One parametrized test (tests/test_integrators_order.py) measures every order.
"""

from __future__ import annotations

from dataclasses import dataclass

from modes import _kernels as K


@dataclass(frozen=True)
class Scheme:
    name: str
    kind: str  # "deterministic" | "stochastic"
    order: int | None
    strong_order: float | None
    stability: float | None  # explicit schemes: |dt * rate| bound on the real axis
    stages: tuple[float, ...]  # stage times in units of dt (for tabulated flows)
    code: int | None  # numba kernel code; None for the python peers (scipy, sdeint)
    interpretation: str = ""  # "ito" | "stratonovich" for stochastic schemes
    description: str = ""

    @property
    def explicit(self) -> bool:
        return self.stability is not None


SCHEMES: dict[str, Scheme] = {
    s.name: s
    for s in [
        Scheme("euler", "deterministic", 1, None, 2.0, (0.0,), K.EULER,
               description="explicit Euler"),
        Scheme("rk2", "deterministic", 2, None, 2.0, (0.0, 1.0), K.HEUN,
               description="Heun's RK2 (the thesis's RK2)"),
        Scheme("rk4", "deterministic", 4, None, 2.785293563405282, (0.0, 0.5, 1.0), K.RK4,
               description="classical RK4"),
        Scheme("etd2", "deterministic", 2, None, None, (0.0, 1.0), K.ETD2,
               description="exponential ETD2RK on the frozen-tension linear part"),
        Scheme("bdf", "deterministic", None, None, None, (), None,
               description="scipy solve_ivp BDF (reference)"),
        Scheme("radau", "deterministic", None, None, None, (), None,
               description="scipy solve_ivp Radau (reference)"),
        Scheme("em", "stochastic", 1, 1.0, 2.0, (0.0,), K.EM, "ito",
               description="Euler-Maruyama (Ito)"),
        Scheme("heun", "stochastic", 2, 1.0, 2.0, (0.0, 1.0), K.SHEUN, "stratonovich",
               description="stochastic Heun (Stratonovich; the thesis's stochastic RK2)"),
        Scheme("expou", "stochastic", 1, 1.0, None, (0.0,), K.EXPOU, "stratonovich",
               description="exponential Euler with exact OU noise increment, tension projection"),
        Scheme("sdeint_ito", "stochastic", 1, 1.0, 2.0, (), None, "ito",
               description="sdeint.itoEuler (peer reference)"),
        Scheme("sdeint_strat", "stochastic", 2, 1.0, 2.0, (), None, "stratonovich",
               description="sdeint.stratHeun (peer reference)"),
    ]
}  # fmt: skip


def get_scheme(name: str) -> Scheme:
    try:
        return SCHEMES[name]
    except KeyError:
        raise ValueError(f"unknown method {name!r}; choose from {sorted(SCHEMES)}") from None


__all__ = ["Scheme", "SCHEMES", "get_scheme"]
