"""Closure conformance kit (DESIGN §3, §11): checks that a closure plugin honours the contract.

Call :func:`check_closure` from your own test suite (or use the ``closure_conformance`` pytest fixture
that granpetsc installs as a pytest plugin)::

    from granpetsc.testing import check_closure
    from my_package.my_closure import MyClosure

    def test_my_closure_conforms():
        check_closure(MyClosure)                       # default diameter 5 mm, ρ_p = 2500 kg/m³
        check_closure(MyClosure, g0="carnahan_starling", diameter=2e-3)   # constructor kwargs

The closure class is built as ``closure_cls(restitution=e, diameter=..., particle_density=...,
**kwargs)`` for every e of the grid, exactly as granpetsc builds it from a scene, and its
``coefficients(phi, theta)`` (θ per unit mass, m²/s²) is checked over a grid of
φ ∈ [1e-6, 0.6] (both sides of 0.49, where the default g0 changes branch), θ ∈ [1e-6, 20] m²/s²
and e ∈ [0.3, 1].  The checks, in order (names as in the failure messages and ``skip=``):

``construct``    the class builds for every e of the grid and has a callable ``coefficients``
``keys``         p, eta, lambda_b, kappa, mu_phi, zeta0, zeta_U are returned
``shapes``       every returned value has the broadcast shape of (φ, θ) for scalar, 1-D, 2-D, 3-D
                 and broadcast ((m, 1) with (1, n)) inputs, and is a float array
``vectorisation`` array evaluation equals point-by-point scalar evaluation (rel. 1e-12)
``finite``       every returned value is finite on the grid
``positivity``   p > 0, η > 0, κ > 0, λ_b ≥ 0, ζ0 ≥ 0
``theta_scaling`` at fixed φ: p ∝ θ; η, λ_b, κ, ζ0 ∝ √θ; μ_φ ∝ θ^{3/2}; ζ_U independent of θ (rel. 1e-10)
``elastic_limit`` at e = 1 there is no dissipation and no Dufour term: ζ0 = ζ_U = μ_φ = 0
                 (to 1e-12 of ν0 = (96/5)(φ/d)√(θ/π), 1 and θκ0/φ respectively)
``zero_terms``   the optional ``zero_terms`` attribute names coefficient keys only, and those are
                 exactly zero everywhere (the core skips them)
``derivatives``  if the closure has a ``derivatives(phi, theta)`` method: its keys are
                 ``"d<key>_dphi"`` / ``"d<key>_dtheta"`` for coefficient keys (any subset), with
                 the broadcast shape, and agree with central finite differences (rel. 1e-6) at every
                 grid point where ``<key>`` is smooth (points where the one-sided differences
                 disagree — a kink such as the g0 branch switch at φ = 0.49 — are skipped)
``parameters``   unphysical parameters are rejected with ``ValueError`` (granpetsc's
                 :class:`~granpetsc.errors.ParameterError` is one): restitution 1.5 and −0.5,
                 diameter −1 mm, particle_density −1 kg/m³

A failure raises :class:`AssertionError` whose message names the check, the closure, the key and the
point (φ, θ, e).  On success a :class:`ConformanceReport` is returned.
"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np

#: Keys every closure's ``coefficients()`` returns (DESIGN §11).
REQUIRED_KEYS = ("p", "eta", "lambda_b", "kappa", "mu_phi", "zeta0", "zeta_U")
#: Packing fractions of the grid: dilute to dense, on both sides of the g0 switch at 0.49.
DEFAULT_PHI = (1e-6, 1e-4, 1e-2, 0.05, 0.1, 0.2, 0.3, 0.4, 0.48, 0.4899, 0.49, 0.4901, 0.5, 0.55, 0.6)
#: Granular temperatures per unit mass [m²/s²].
DEFAULT_THETA = (1e-6, 1e-3, 0.05, 1.0, 20.0)
#: Restitution coefficients; e = 1 is always checked by ``elastic_limit``.
DEFAULT_RESTITUTION = (0.3, 0.5, 0.7, 0.9, 0.99, 1.0)
#: Constructor arguments granpetsc always passes, with the kit's default values.
DEFAULT_PARAMS = {"diameter": 5e-3, "particle_density": 2500.0}
#: θ exponent of each coefficient (closures.md §1, §5.12).
THETA_EXPONENTS = {"p": 1.0, "eta": 0.5, "lambda_b": 0.5, "kappa": 0.5, "zeta0": 0.5,
                   "mu_phi": 1.5, "zeta_U": 0.0}
#: Every check, in the order run.
CHECKS = ("construct", "keys", "shapes", "vectorisation", "finite", "positivity", "theta_scaling",
          "elastic_limit", "zero_terms", "derivatives", "parameters")

_DERIV_KEY = re.compile(r"^d(?P<key>.+)_d(?P<var>phi|theta)$")


@dataclasses.dataclass
class ConformanceReport:
    """What :func:`check_closure` checked: the closure, the checks passed and skipped, and notes."""

    closure: str
    passed: list
    skipped: list
    notes: list

    def __str__(self):
        lines = [f"{self.closure}: {len(self.passed)} checks passed ({', '.join(self.passed)})"]
        if self.skipped:
            lines.append(f"  skipped: {', '.join(self.skipped)}")
        lines.extend(f"  note: {n}" for n in self.notes)
        return "\n".join(lines)


class _Checker:
    def __init__(self, cls, phis, thetas, es, params):
        self.cls = cls
        self.cname = getattr(cls, "__qualname__", repr(cls))
        self.phis = np.asarray(phis, dtype=float)
        self.thetas = np.asarray(thetas, dtype=float)
        self.es = [float(e) for e in es]
        self.params = params
        self.notes = []
        self.instances = {}
        # the evaluation grid: φ along the last axis, θ along the first
        self.PHI, self.THETA = np.meshgrid(self.phis, self.thetas)

    # ----------------------------------------------------------------- helpers
    def fail(self, check, detail, key=None, phi=None, theta=None, e=None):
        where = []
        if phi is not None:
            where.append(f"phi={float(phi):.6g}")
        if theta is not None:
            where.append(f"theta={float(theta):.6g}")
        if e is not None:
            where.append(f"e={float(e):.6g}")
        what = f"{self.cname}" + (f" key {key!r}" if key else "")
        at = f" at ({', '.join(where)})" if where else ""
        raise AssertionError(f"closure conformance check '{check}' failed for {what}{at}: {detail}")

    def fail_at(self, check, bad, detail, key, e, values=None):
        """Fail at the first True entry of the grid mask ``bad``."""
        idx = tuple(int(i[0]) for i in np.nonzero(bad))
        extra = ""
        if values is not None:
            extra = "; " + ", ".join(f"{n} = {np.asarray(v)[idx]!r}" for n, v in values.items())
        n_bad = int(np.count_nonzero(bad))
        self.fail(check, f"{detail} ({n_bad} of {bad.size} grid points){extra}", key=key,
                  phi=self.PHI[idx], theta=self.THETA[idx], e=e)

    def build(self, e, check="construct"):
        if e in self.instances:
            return self.instances[e]
        try:
            inst = self.cls(restitution=e, **self.params)
        except Exception as exc:  # noqa: BLE001 - reported as a conformance failure
            self.fail(check, f"constructor raised {type(exc).__name__}: {exc}", e=e)
        if not callable(getattr(inst, "coefficients", None)):
            self.fail(check, "the instance has no callable coefficients(phi, theta)", e=e)
        self.instances[e] = inst
        return inst

    def evaluate(self, e, phi=None, theta=None, check="keys"):
        inst = self.build(e)
        phi = self.PHI if phi is None else phi
        theta = self.THETA if theta is None else theta
        try:
            k = inst.coefficients(phi, theta)
        except Exception as exc:  # noqa: BLE001
            self.fail(check, f"coefficients() raised {type(exc).__name__}: {exc}", e=e,
                      phi=np.min(phi), theta=np.min(theta))
        if not hasattr(k, "keys"):
            self.fail(check, f"coefficients() must return a mapping, got {type(k).__name__}", e=e)
        return k

    # ------------------------------------------------------------------ checks
    def check_construct(self):
        for e in self.es + [1.0]:
            self.build(e)

    def check_keys(self):
        for e in self.es:
            k = self.evaluate(e)
            missing = [n for n in REQUIRED_KEYS if n not in k]
            if missing:
                self.fail("keys", f"coefficients() lacks {missing}; returned keys {sorted(k)}",
                          key=missing[0], e=e)

    def check_shapes(self):
        rng = np.random.default_rng(20250101)
        cases = [
            ((), ()),
            ((7,), (7,)),
            ((3, 4), (3, 4)),
            ((2, 3, 4), ()),
            ((5, 1), (1, 6)),
            ((), (4,)),
        ]
        for e in self.es:
            for phi_shape, theta_shape in cases:
                phi = rng.uniform(self.phis.min(), self.phis.max(), phi_shape)
                theta = rng.uniform(self.thetas.min(), self.thetas.max(), theta_shape)
                if phi_shape == ():
                    phi = float(phi)
                if theta_shape == ():
                    theta = float(theta)
                shape = np.broadcast_shapes(np.shape(phi), np.shape(theta))
                k = self.evaluate(e, phi, theta, check="shapes")
                for name, value in k.items():
                    got = np.shape(value)
                    if got != shape:
                        self.fail("shapes", f"phi shape {phi_shape} with theta shape {theta_shape} "
                                  f"gave shape {got}, expected {shape}", key=name, e=e)
                    kind = np.asarray(value).dtype.kind
                    if kind not in "fiu":
                        self.fail("shapes", f"dtype {np.asarray(value).dtype} is not a real number type",
                                  key=name, e=e)

    def check_vectorisation(self):
        for e in self.es:
            k = self.evaluate(e)
            for j, i in [(0, 0), (-1, -1), (len(self.thetas) // 2, len(self.phis) // 2),
                         (0, -1), (-1, 0)]:
                phi, theta = float(self.PHI[j, i]), float(self.THETA[j, i])
                ks = self.evaluate(e, phi, theta, check="vectorisation")
                for name in k:
                    a, b = np.asarray(k[name])[j, i], np.asarray(ks[name])
                    if not (a == b or abs(a - b) <= 1e-12 * max(abs(a), abs(b))
                            or (np.isnan(a) and np.isnan(b))):
                        self.fail("vectorisation", f"array evaluation gives {a!r}, scalar "
                                  f"evaluation {float(b)!r}", key=name, phi=phi, theta=theta, e=e)

    def check_finite(self):
        for e in self.es:
            k = self.evaluate(e)
            for name, value in k.items():
                value = np.asarray(value, dtype=float)
                bad = ~np.isfinite(value)
                if np.any(bad):
                    self.fail_at("finite", bad, "non-finite value", name, e, {name: value})

    def check_positivity(self):
        for e in self.es:
            k = self.evaluate(e)
            for name, strict in (("p", True), ("eta", True), ("kappa", True), ("lambda_b", False),
                                 ("zeta0", False)):
                value = np.asarray(k[name], dtype=float)
                bad = ~(value > 0.0) if strict else ~(value >= 0.0)
                if np.any(bad):
                    rel = "> 0" if strict else ">= 0"
                    self.fail_at("positivity", bad, f"must be {rel}", name, e, {name: value})

    def check_theta_scaling(self):
        s = 4.0
        for e in self.es:
            k1 = self.evaluate(e)
            k2 = self.evaluate(e, self.PHI, s * self.THETA, check="theta_scaling")
            for name, alpha in THETA_EXPONENTS.items():
                a1 = np.asarray(k1[name], dtype=float)
                a2 = np.asarray(k2[name], dtype=float)
                expect = s**alpha * a1
                scale = np.max(np.abs(expect), axis=-1, keepdims=True)  # per θ row
                bad = ~(np.abs(a2 - expect) <= 1e-10 * np.abs(expect) + 1e-14 * scale)
                if np.any(bad):
                    self.fail_at("theta_scaling", bad,
                                 f"expected {name} ∝ theta^{alpha:g}: value at 4*theta should be "
                                 f"{s**alpha:g} times the value at theta", name, e,
                                 {"at theta": a1, "at 4*theta": a2})

    def check_elastic_limit(self):
        e = 1.0
        k = self.evaluate(e, check="elastic_limit")
        d = float(self.params.get("diameter", DEFAULT_PARAMS["diameter"]))
        rho_p = float(self.params.get("particle_density", DEFAULT_PARAMS["particle_density"]))
        sq = np.sqrt(self.THETA)
        nu0 = (96.0 / 5.0) * (self.PHI / d) * sq / math.sqrt(math.pi)
        kappa0 = 3.75 * (5.0 * math.sqrt(math.pi) / 96.0) * rho_p * d * sq
        for name, scale, what in (("zeta0", nu0, "no dissipation at e = 1"),
                                  ("zeta_U", np.ones_like(nu0), "no dissipation at e = 1"),
                                  ("mu_phi", self.THETA * kappa0 / self.PHI, "no Dufour term at e = 1")):
            value = np.asarray(k[name], dtype=float)
            bad = ~(np.abs(value) <= 1e-12 * scale)
            if np.any(bad):
                self.fail_at("elastic_limit", bad, f"{name} must vanish ({what})", name, e,
                             {name: value})

    def check_zero_terms(self):
        for e in self.es + [1.0]:
            inst = self.build(e)
            zero = getattr(inst, "zero_terms", frozenset())
            if isinstance(zero, str) or not all(isinstance(z, str) for z in zero):
                self.fail("zero_terms", f"zero_terms must be a set of key names, got {zero!r}", e=e)
            unknown = sorted(set(zero) - set(REQUIRED_KEYS))
            if unknown:
                self.fail("zero_terms", f"declares {unknown}, which are not coefficient keys "
                          f"({', '.join(REQUIRED_KEYS)})", key=unknown[0], e=e)
            if not zero:
                continue
            k = self.evaluate(e, check="zero_terms")
            for name in sorted(zero):
                value = np.asarray(k[name], dtype=float)
                bad = value != 0.0
                if np.any(bad):
                    self.fail_at("zero_terms", bad, "declared zero (zero_terms) but is not exactly 0",
                                 name, e, {name: value})

    def check_derivatives(self):
        inst0 = self.build(self.es[0])
        if not callable(getattr(inst0, "derivatives", None)):
            self.notes.append("no derivatives() method: derivative check not applicable")
            return False
        for e in self.es:
            inst = self.build(e)
            k = self.evaluate(e)
            try:
                dk = inst.derivatives(self.PHI, self.THETA)
            except Exception as exc:  # noqa: BLE001
                self.fail("derivatives", f"derivatives() raised {type(exc).__name__}: {exc}", e=e)
            names = list(dk)
            if not names:
                self.fail("derivatives", "derivatives() returned no entries", e=e)
            for dname in names:
                m = _DERIV_KEY.match(dname)
                if m is None or m["key"] not in k:
                    self.fail("derivatives", "derivative keys must be 'd<key>_dphi' or "
                              f"'d<key>_dtheta' for a coefficient key; got {dname!r}", key=dname, e=e)
                key, var = m["key"], m["var"]
                value = np.asarray(dk[dname], dtype=float)
                if value.shape != self.PHI.shape:
                    self.fail("derivatives", f"shape {value.shape}, expected {self.PHI.shape}",
                              key=dname, e=e)
                x = self.PHI if var == "phi" else self.THETA
                h = 1e-6 * x
                if var == "phi":
                    kp = self.evaluate(e, self.PHI + h, self.THETA, check="derivatives")
                    km = self.evaluate(e, self.PHI - h, self.THETA, check="derivatives")
                else:
                    kp = self.evaluate(e, self.PHI, self.THETA + h, check="derivatives")
                    km = self.evaluate(e, self.PHI, self.THETA - h, check="derivatives")
                f0 = np.asarray(k[key], dtype=float)
                fp = np.asarray(kp[key], dtype=float)
                fm = np.asarray(km[key], dtype=float)
                central = (fp - fm) / (2.0 * h)
                fwd, bwd = (fp - f0) / h, (f0 - fm) / h
                ref = np.abs(central) + np.abs(f0) / x
                smooth = np.abs(fwd - bwd) <= 1e-3 * ref
                n_kink = int(np.count_nonzero(~smooth))
                if n_kink:
                    self.notes.append(f"derivatives: {dname} at e={e:g} skipped {n_kink} point(s) "
                                      "where the coefficient is not smooth")
                bad = smooth & ~(np.abs(value - central) <= 1e-6 * ref)
                if np.any(bad):
                    self.fail_at("derivatives", bad, "declared derivative disagrees with central "
                                 "finite differences", dname, e,
                                 {"declared": value, "finite difference": central})
        return True

    def check_parameters(self):
        cases = [("restitution", 1.5), ("restitution", -0.5), ("diameter", -1e-3),
                 ("particle_density", -1.0)]
        for name, bad in cases:
            args = {"restitution": 0.7, **self.params, name: bad}
            try:
                self.cls(**args)
            except ValueError:
                continue
            except Exception as exc:  # noqa: BLE001
                self.fail("parameters", f"{name}={bad!r} raised {type(exc).__name__}: {exc}; "
                          "expected ValueError (granpetsc.errors.ParameterError)", key=name)
            self.fail("parameters", f"{name}={bad!r} was accepted; an unphysical parameter must "
                      "raise ValueError (granpetsc.errors.ParameterError)", key=name)


def check_closure(closure_cls, *, phi_grid=None, theta_grid=None, restitution_grid=None, skip=(),
                  **kwargs):
    """Check that ``closure_cls`` honours the granpetsc closure contract (module docstring).

    ``kwargs`` are passed to the constructor besides ``restitution`` (which the kit varies);
    ``diameter`` defaults to 5e-3 m and ``particle_density`` to 2500 kg/m³.  ``phi_grid``,
    ``theta_grid`` [m²/s²] and ``restitution_grid`` replace the default grids; ``skip`` names checks
    (of :data:`CHECKS`) not to run.  Raises :class:`AssertionError` naming the check, key and
    (φ, θ, e) on the first failure; returns a :class:`ConformanceReport` otherwise.
    """
    skip = {skip} if isinstance(skip, str) else set(skip)
    unknown = sorted(skip - set(CHECKS))
    if unknown:
        raise ValueError(f"unknown conformance checks {unknown}; the checks are {', '.join(CHECKS)}")
    if "restitution" in kwargs:
        raise TypeError("check_closure varies the restitution itself; use restitution_grid=")
    params = {**DEFAULT_PARAMS, **kwargs}
    checker = _Checker(
        closure_cls,
        DEFAULT_PHI if phi_grid is None else phi_grid,
        DEFAULT_THETA if theta_grid is None else theta_grid,
        DEFAULT_RESTITUTION if restitution_grid is None else restitution_grid,
        params,
    )
    passed, skipped = [], []
    for name in CHECKS:
        if name in skip:
            skipped.append(name)
            continue
        result = getattr(checker, "check_" + name)()
        (skipped if result is False else passed).append(name)
    return ConformanceReport(checker.cname, passed, skipped, checker.notes)
