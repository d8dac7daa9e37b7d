"""The friction model classes of Section 2.3 and the regressor Y of Section 2.4.

Pure core, no ROS. Per axis, eq. (4)::

    g+(q, dq) =  a_c+ + a_v+ dq + a_p1+ sin(w_p q) + a_p2+ cos(w_p q)    (dq >= 0)
    g-(q, dq) = -a_c- + a_v- dq + a_p1- sin(w_p q) + a_p2- cos(w_p q)    (dq <  0)

with a_p1 = b_p cos(phi_p), a_p2 = b_p sin(phi_p), so that b_p sin(w_p q + phi_p) is linear in
the parameters. The full parameter vector has 18 entries (layout in ControllerState.msg):
theta_1, theta_2, then per direction (+ then -) and axis (x then y) the four friction
parameters [a_c, a_v, a_p1, a_p2]. Inertia is shared by both directions.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

N_PARAMS = 18
MODEL_CLASSES = ('none', 'coulomb', 'viscous', 'full')
# Which of [a_c, a_v, a_p1, a_p2] each class uses.
CLASS_TERMS = {
    'none': (False, False, False, False),
    'coulomb': (True, False, False, False),
    'viscous': (True, True, False, False),
    'full': (True, True, True, True),
}
TERM_NAMES = ('a_c', 'a_v', 'a_p1', 'a_p2')


def mass_index(axis: int) -> int:
    """Index of the inertia parameter of an axis (0 = x, 1 = y)."""
    return axis


def friction_index(axis: int, positive: bool) -> int:
    """Index of the first of the four friction parameters of an axis and direction."""
    return 2 + 4 * axis + (0 if positive else 8)


def parameter_names() -> list[str]:
    """Names of the 18 parameters in vector order."""
    names = ['theta_1_x_kg', 'theta_2_y_kg']
    for sign in ('pos', 'neg'):
        for axis in ('x', 'y'):
            names += [f'{axis}_{t}_{sign}' for t in TERM_NAMES]
    return names


@dataclass(frozen=True)
class AxisNominal:
    """The controller's nominal model of one axis (SI). Never read from the emulator."""

    mass_kg: float
    coulomb_pos_n: float
    coulomb_neg_n: float
    viscous_pos_nspm: float
    viscous_neg_nspm: float
    periodic_pos_n: float
    periodic_neg_n: float
    periodic_phase_pos_rad: float
    periodic_phase_neg_rad: float
    periodic_freq_radpm: float   # w_p, assumed known exactly (belt-wheel geometry)

    def direction_terms(self, positive: bool) -> tuple[float, float, float, float]:
        """[a_c, a_v, a_p1, a_p2] of one direction, such that g+/- of eq. (4) equals the friction
        W sgn(dq) + a_v dq of the rig's model with these nominal values."""
        if positive:
            b, phi = self.periodic_pos_n, self.periodic_phase_pos_rad
            return self.coulomb_pos_n, self.viscous_pos_nspm, b * math.cos(phi), b * math.sin(phi)
        # The rig's friction is W sgn(dq) with W = a_c + b_p sin(w_p q + phi): for dq < 0 the
        # harmonic term enters with a minus sign, absorbed here into a_p1-, a_p2- (eq. 4).
        b, phi = self.periodic_neg_n, self.periodic_phase_neg_rad
        return self.coulomb_neg_n, self.viscous_neg_nspm, -b * math.cos(phi), -b * math.sin(phi)


def nominal_vector(x: AxisNominal, y: AxisNominal) -> list[float]:
    """The 18-vector of the nominal model (all terms, whatever the class)."""
    theta = [0.0] * N_PARAMS
    for axis, nom in ((0, x), (1, y)):
        theta[mass_index(axis)] = nom.mass_kg
        for positive in (True, False):
            i = friction_index(axis, positive)
            theta[i:i + 4] = nom.direction_terms(positive)
    return theta


def class_mask(model_class: str) -> list[bool]:
    """Which of the 18 parameters a friction model class uses (inertia always)."""
    if model_class not in CLASS_TERMS:
        raise ValueError(f'friction_model = {model_class!r}; allowed: {" | ".join(MODEL_CLASSES)}')
    terms = CLASS_TERMS[model_class]
    mask = [True, True] + [False] * 16
    for axis in (0, 1):
        for positive in (True, False):
            i = friction_index(axis, positive)
            mask[i:i + 4] = terms
    return mask


def friction_regressor(q: float, dq: float, freq_radpm: float) -> tuple[bool, tuple[float, float, float, float]]:
    """Direction and the regressor row of [a_c, a_v, a_p1, a_p2] at (q, dq), per eq. (4)."""
    positive = dq >= 0.0
    wq = freq_radpm * q
    return positive, (1.0 if positive else -1.0, dq, math.sin(wq), math.cos(wq))


def friction_force(theta: list[float], axis: int, q: float, dq: float, freq_radpm: float) -> float:
    """g(q, dq) of one axis for the parameter vector theta (18 entries)."""
    positive, y = friction_regressor(q, dq, freq_radpm)
    i = friction_index(axis, positive)
    return sum(yi * ti for yi, ti in zip(y, theta[i:i + 4]))
