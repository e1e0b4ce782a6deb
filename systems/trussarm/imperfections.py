"""How a built Trussarm differs from its model: the imperfections the thesis names.

Source: Lee 2000 (thesis), section 2.1 (actuators: an optical encoder per motor, the
transmission ratios 2,771,638 / 1,422,878 / 1,767,652 / 2,660,782 counts per metre of
modules 1–4), chapter 3 and section 2.2 (the module constants ``h1`` = 29.14 cm, ``lm`` =
27.33 cm, ``δ1`` = 0.95 cm, ``δ2`` = 4.83 cm; actuators 31.2–46.4 cm, i.e. 38.8 cm at zero
extension), section 5.1.3 (the nonlinear characteristics or backlash of the actuators and
the load on the structure near the edge of the workspace, "not modelled quantitatively at
this time").  The thesis's simulation of chapter 6 used "a linear error model added to the
forward kinematics", fitted to "the series of data collected from the previous
experiments"; neither the model nor the data are in its text.  This module derives the
real arm from the arm instead, so the coarse-positioning error is an outcome:

* **Dimensions** (``dimension_tolerance``, m): each module's ``h1``, ``lm``, ``δ1`` and
  ``δ2`` differ from the nominal by an independent draw, uniform in
  ``±dimension_tolerance``.  The thesis gives these constants to 0.1 mm; the default
  0.05 mm, half that last digit, is a reading of that precision as the tolerance (no
  tolerance is stated) [G].
* **Actuator zeros** (``zero_tolerance``, m): each actuator's length at zero encoder count
  differs from the nominal 0.388 m by an independent uniform draw in ``±zero_tolerance``.
  The thesis gives the length only to the millimetre (31.2–46.4 cm), so the default
  0.5 mm is the same reading [G].  This term dominates: a tip error of the order of a
  millimetre on the two-module arm (measured, see the Trussarm comparison notes).
* **Encoder resolution** (``counts_per_metre`` per module, the thesis's ratios by
  default): the servo holds an actuator at a whole count, so the real extension is the
  commanded one rounded to ``1/counts_per_metre`` (0.36–0.70 µm: negligible, included
  because the thesis states it).
* **Not modelled**: backlash and structural flexibility under gravity, which the thesis
  names but does not quantify, and the fitted linear model, whose numbers are lost
  (:class:`systems.trussarm.blocks.LinearErrorModel` is kept for a user who has one).

The draws come from one ``seed`` (one built arm per seed); the same seed gives the same
arm.  :func:`realise` turns the parameters into a :class:`RealArm` of a given size.
"""

import dataclasses as dc
import math
from typing import List

import numpy as np

from systems.trussarm import chain
from systems.trussarm import geometry as geo
from systems.trussarm.measures import ENCODER_COUNTS_PER_METRE
from systems.common.validation import ParameterError, as_finite_vector, whole_number

__all__ = ["DIMENSIONS", "Imperfections", "RealArm", "realise"]

#: The module constants a tolerance applies to (fields of :class:`geometry.ModuleGeometry`).
DIMENSIONS = ("h1", "lm", "delta1", "delta2")


def _tolerance(name: str, value) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise ParameterError(name, f"expected a tolerance >= 0 m, got {value!r}") from exc
    if not (math.isfinite(x) and 0.0 <= x < 0.01):
        raise ParameterError(name, f"expected a tolerance in [0, 0.01) m, got {value!r}")
    return x


@dc.dataclass(frozen=True)
class Imperfections:
    """The imperfections of a built arm (module docstring): ``dimension_tolerance`` and
    ``zero_tolerance`` (m, half-widths of uniform draws), ``counts_per_metre`` (one per
    module, or empty: the thesis's ratios of the first ``n`` modules, the convention of
    the actuator speed limits (:func:`systems.trussarm.measures.actuator_speed_limits`),
    so one arm has one set of encoders; 0 for a module
    switches its rounding off; kept as a tuple) and the ``seed`` of the draws, checked
    once, on construction. The scenario's ``imperfections`` (a Trussarm controller's) is
    this record plus whether the built arm has them."""

    dimension_tolerance: float = 5e-5
    zero_tolerance: float = 5e-4
    counts_per_metre: List[float] = dc.field(default_factory=tuple)
    seed: int = 0

    def __post_init__(self):
        object.__setattr__(self, "dimension_tolerance",
                           _tolerance("dimension_tolerance", self.dimension_tolerance))
        object.__setattr__(self, "zero_tolerance",
                           _tolerance("zero_tolerance", self.zero_tolerance))
        try:
            counts = tuple(float(c) for c in
                           np.asarray(self.counts_per_metre, float).reshape(-1))
        except (TypeError, ValueError):
            raise ParameterError("counts_per_metre", "expected numbers (counts per metre), "
                                 f"got {self.counts_per_metre!r}") from None
        if any(not math.isfinite(c) or c < 0 for c in counts):
            raise ParameterError("counts_per_metre", "expected counts per metre >= 0 (0: no "
                                                     f"rounding), got {list(counts)}")
        object.__setattr__(self, "counts_per_metre", counts)
        if isinstance(self.seed, bool) or int(self.seed) != self.seed or self.seed < 0:
            raise ParameterError("seed", f"expected a whole number >= 0, got {self.seed!r}")
        object.__setattr__(self, "seed", int(self.seed))

    def counts_for(self, modules: int) -> np.ndarray:
        """Counts per metre of each of ``modules`` modules (module docstring)."""
        n = whole_number("modules", modules)
        if self.counts_per_metre:
            if len(self.counts_per_metre) != n:
                raise ParameterError("counts_per_metre", f"expected {n} values (one per "
                                     f"module), got {len(self.counts_per_metre)}")
            return np.array(self.counts_per_metre)
        if n > len(ENCODER_COUNTS_PER_METRE):
            raise ParameterError("counts_per_metre", f"the thesis states 4 modules' ratios; "
                                 f"give {n} values for a {n}-module arm")
        return np.array(ENCODER_COUNTS_PER_METRE[:n])


@dc.dataclass(frozen=True)
class RealArm:
    """One built arm: ``geometries`` (one :class:`geometry.ModuleGeometry` per module),
    ``zero_offsets (3n,)`` (m, real minus nominal length at zero count), ``counts (3n,)``
    (counts per metre of each actuator, 0 = no rounding) and the ``nominal`` geometry the
    controller's model uses."""

    geometries: tuple
    zero_offsets: np.ndarray
    counts: np.ndarray
    nominal: geo.ModuleGeometry

    @property
    def modules(self) -> int:
        return len(self.geometries)

    def lengths(self, model_lengths) -> np.ndarray:
        """Real actuator lengths ``(3n,)`` for the lengths the servos hold in the model's
        terms: the extension rounded to the encoder count, plus the real zero length."""
        L = as_finite_vector("model_lengths", model_lengths, 3 * self.modules)
        k = L - self.nominal.actuator_base
        rounded = np.where(self.counts > 0, np.round(k * self.counts)
                           / np.where(self.counts > 0, self.counts, 1.0), k)
        return self.nominal.actuator_base + self.zero_offsets + rounded

    def configuration(self, model_lengths, guess=None):
        """``(q (3n,), converged)`` of the real arm: each module's forward kinematics with
        its own geometry, from ``guess`` (e.g. the model's configuration) when given."""
        L = self.lengths(model_lengths).reshape(self.modules, 3)
        g = None if guess is None else np.asarray(guess, float).reshape(self.modules, 3)
        q = np.empty((self.modules, 3))
        ok = True
        for i, gi in enumerate(self.geometries):
            qi, c = geo.module_from_actuators(L[i], gi, q_guess=None if g is None else g[i])
            q[i], ok = qi, ok and bool(c)
        return q.reshape(-1), ok

    def tip(self, model_lengths, tool=(0.0, 0.0, 0.0), guess=None):
        """``(x (3,), converged)``: the real tip for the servos' lengths."""
        q, ok = self.configuration(model_lengths, guess)
        if not ok:
            return np.full(3, np.nan), False
        x, _ = chain.forward_kinematics(q, tool=tool)
        return np.asarray(x, float), True


def realise(imperfections: Imperfections, modules: int,
            nominal: geo.ModuleGeometry = geo.TRUSSARM_II) -> RealArm:
    """Draw one arm of ``modules`` modules from ``imperfections`` (its ``seed``): per module
    the four dimensions, then per actuator the zero offset, in that order."""
    if not isinstance(imperfections, Imperfections):
        raise ParameterError("imperfections", f"expected an Imperfections, got "
                                              f"{imperfections!r}")
    n = whole_number("modules", modules)
    g = geo.check_geometry(nominal)
    rng = np.random.default_rng(imperfections.seed)
    tol = imperfections.dimension_tolerance
    geometries = tuple(
        dc.replace(g, **{d: getattr(g, d) + float(e)
                         for d, e in zip(DIMENSIONS, rng.uniform(-tol, tol, len(DIMENSIONS)))})
        for _ in range(n))
    zero = rng.uniform(-imperfections.zero_tolerance, imperfections.zero_tolerance, 3 * n)
    counts = np.repeat(imperfections.counts_for(n), 3)
    return RealArm(geometries, zero, counts, g)
