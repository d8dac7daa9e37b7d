"""The real rig's dynamics beyond the Appendix model, as optional effects of one plant axis.

Pure (no ROS), SI, deterministic (seeded). Every effect is off by default; with all of them
off the plant is the Appendix's, integrated exactly by :mod:`plant` (bit for bit as before).
The paper names these differences between its simulation model and the rig (Section 6 and
the notes to Table 2). It gives no numbers for them: the values of the packaged ``rig``
plant are assumptions (config/plants/rig.yaml, and the README's "Emulating the real rig").

Per axis, with theta the axis' inertia of Table 2:

* **Flexible transmission** (``resonance_hz`` > 0). The motor side, of mass
  m_m = r theta (``motor_mass_fraction``), carries the amplifier force and the torque ripple.
  The carriage, of mass m_c = theta - m_m, is coupled to it by a spring k and a damper c (belt,
  spindle, connecting springs). Both are set from the first resonance w_r = 2 pi f_r and its
  damping ratio zeta: with mu = m_m m_c / theta, k = w_r^2 mu and c = 2 zeta w_r mu. Then the
  relative motion z_m - z_c of the free, frictionless pair oscillates at w_r with damping
  ratio zeta. The encoder is on the motor shaft (``encoder_side: motor``, as on the rig) or
  on the carriage.
* **Friction, where the paper puts it.** The Appendix friction (Coulomb, viscous, periodic;
  direction dependent) is a function of the motor coordinate, which the paper measures and
  compensates. The periodic part comes from the motor's shaft, bearings and belt wheel
  (Section 2.3), so it stays on the motor side, with a share 1 - s of the Coulomb and viscous
  friction. The carriage's slides carry the share s (``carriage_friction_share``). Each body
  sticks and breaks away as in the Appendix: at rest it stays at rest while the force on it
  is within its static friction level.
* **Backlash** (``backlash_m``): a dead band of that width in the transmission. The spring
  and the damper act only once the band is closed. This needs the flexible transmission.
* **Low-velocity friction** (Stribeck): each body's Coulomb level is
  a_c (1 + (rho - 1) exp(-(v / v_s)^2)). rho = ``stribeck_ratio`` is the breakaway force
  over the Coulomb force, v_s = ``stribeck_velocity_mps``. At rest the axis breaks away only
  above rho a_c plus the periodic level.
* **Coulomb drift**: a_c (1 + D(t)). D is a reflected random walk in [-A, A]
  (A = ``coulomb_drift``), with RMS rate ``coulomb_drift_rate_per_s`` per sqrt(s). It is
  drawn once a sample from its own seeded generator, so the ripple's draws are unchanged.
* **Current loop** (``current_loop_hz`` > 0): the amplifier force follows the DA command u/K
  through a first-order lag with that -3 dB bandwidth, or a second-order one
  (``current_loop_order`` 2, damping ``current_loop_damping``). It is integrated exactly over
  each sub-step (the command is held).

The rig's transport and computation delay (``delay_samples``, the DA code applied that many
samples late) is the plant's (:mod:`plant`), before this module.

Integration: the friction switches (stick, breakaway, reversal) make the motion nonlinear,
so an axis with any effect on is integrated with fixed sub-steps of at most 0.5 ms and at
most 0.05 / w_r (symplectic Euler, forces held over a sub-step). A body whose velocity would
change sign inside a sub-step stops there, at rest. The current loop is exact per sub-step.
"""
from __future__ import annotations

import math
import random

from xytable_hw_sim.rig_effects import AxisEffects

MAX_SUBSTEP_S = 0.0005         # sub-step bound with any effect on [s]
RESONANCE_STEP = 0.05          # and at most this many radians of the resonance a sub-step


def _sgn(v: float) -> float:
    return 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)


class CurrentLoop:
    """The amplifier force following u/K: first- or second-order lag, exact per sub-step."""

    def __init__(self, e: AxisEffects, h: float) -> None:
        self.force = 0.0
        self.rate = 0.0
        self.ideal = e.current_loop_hz <= 0.0
        if self.ideal:
            return
        w = 2.0 * math.pi * e.current_loop_hz
        self.order = e.current_loop_order
        if self.order == 1:
            self._alpha = -math.expm1(-w * h)
            return
        from scipy.linalg import expm
        import numpy as np
        zeta = e.current_loop_damping
        # x = [F, dF]: dx = [[0, 1], [-w^2, -2 zeta w]] x + [0, w^2] u, u held over h
        a = np.array([[0.0, 1.0, 0.0], [-w * w, -2.0 * zeta * w, w * w], [0.0, 0.0, 0.0]])
        phi = expm(a * h)
        self._m = [[float(phi[i][j]) for j in range(3)] for i in range(2)]

    def step(self, command_n: float) -> float:
        """Advance one sub-step with the command held; the force at its end [N]."""
        if self.ideal:
            self.force = command_n
        elif self.order == 1:
            self.force += (command_n - self.force) * self._alpha
        else:
            m, f, r = self._m, self.force, self.rate
            self.force = m[0][0] * f + m[0][1] * r + m[0][2] * command_n
            self.rate = m[1][0] * f + m[1][1] * r + m[1][2] * command_n
        return self.force


class EffectAxis:
    """One axis with the rig's effects: motor side, carriage, current loop, drift."""

    def __init__(self, p, e: AxisEffects, z0: float, dt: float, seed: int, axis: str) -> None:
        self.p, self.e = p, e
        self.two_body = e.resonance_hz > 0.0
        m = p.mass_kg
        h_max = MAX_SUBSTEP_S
        if self.two_body:
            self.m_m = e.motor_mass_fraction * m
            self.m_c = m - self.m_m
            mu = self.m_m * self.m_c / m
            w = 2.0 * math.pi * e.resonance_hz
            self.k = w * w * mu
            self.c = 2.0 * e.resonance_damping * w * mu
            h_max = min(h_max, RESONANCE_STEP / w)
            self.share = e.carriage_friction_share
        else:
            self.m_m, self.m_c, self.k, self.c, self.share = m, 0.0, 0.0, 0.0, 0.0
        self.n_sub = max(1, int(math.ceil(dt / h_max - 1e-9)))
        self.h = dt / self.n_sub
        self.dt = dt
        self.zm = self.zc = float(z0)
        self.vm = self.vc = 0.0
        self.loop = CurrentLoop(e, self.h)
        self.drift = 0.0
        self._drift_rng = random.Random(f'coulomb-drift-{seed}-{axis}')
        self._half_band = 0.5 * e.backlash_m
        self.friction_n = 0.0

    # ------------------------------------------------------------------ friction levels
    def _coulomb(self, direction: float, speed: float) -> float:
        """The whole axis' Coulomb level for a direction (0: the mean), with drift and the
        Stribeck term at that speed [N]."""
        p = self.p
        if direction > 0.0:
            a_c = p.coulomb_pos_n
        elif direction < 0.0:
            a_c = p.coulomb_neg_n
        else:
            a_c = 0.5 * (p.coulomb_pos_n + p.coulomb_neg_n)
        a_c *= 1.0 + self.drift
        rho = self.e.stribeck_ratio
        if rho != 1.0:
            a_c *= 1.0 + (rho - 1.0) * math.exp(-(speed / self.e.stribeck_velocity_mps) ** 2)
        return a_c

    def _periodic(self, z: float, direction: float) -> float:
        p = self.p
        if direction > 0.0:
            b, phi = p.periodic_pos_n, p.periodic_phase_pos_rad
        elif direction < 0.0:
            b, phi = p.periodic_neg_n, p.periodic_phase_neg_rad
        else:
            b = 0.5 * (p.periodic_pos_n + p.periodic_neg_n)
            phi = 0.5 * (p.periodic_phase_pos_rad + p.periodic_phase_neg_rad)
        return b * math.sin(p.periodic_freq_radpm * z + phi)

    def _viscous(self, direction: float) -> float:
        return self.p.viscous_pos_nspm if direction > 0.0 else self.p.viscous_neg_nspm

    # ------------------------------------------------------------------------- bodies
    def _body(self, m: float, z: float, v: float, applied: float, share: float,
              periodic: bool) -> tuple[float, float, float]:
        """One sub-step of one body (Karnopp stick-slip, symplectic Euler): (z, v, friction)."""
        h = self.h
        if v == 0.0:
            level = share * self._coulomb(0.0, 0.0) + (self._periodic(z, 0.0) if periodic else 0.0)
            if abs(applied) <= level:
                return z, 0.0, applied              # sticks: static friction balances it
            d = _sgn(applied)
            v_new = (applied - d * level) / m * h   # breaks away in the direction of the force
            return z + v_new * h, v_new, d * level
        d = _sgn(v)
        level = share * self._coulomb(d, abs(v)) + (self._periodic(z, d) if periodic else 0.0)
        friction = d * level + share * self._viscous(d) * v
        v_new = v + (applied - friction) / m * h
        if v_new * d <= 0.0:
            v_new = 0.0                             # stops inside the sub-step
        return z + v_new * h, v_new, friction

    def spring_force(self) -> float:
        """The transmission's force on the carriage (and minus it on the motor side) [N]."""
        delta = self.zm - self.zc
        half = self._half_band
        if delta > half:
            stretch = delta - half
        elif delta < -half:
            stretch = delta + half
        else:
            return 0.0                              # inside the backlash: no contact
        return self.k * stretch + self.c * (self.vm - self.vc)

    def step(self, command_n: float, ripple_n: float) -> None:
        """One sample with the DA force command held (u/K) and the ripple drawn for it."""
        e = self.e
        if e.coulomb_drift > 0.0:
            self.drift_step()
        motor_share = 1.0 - self.share
        friction = 0.0
        for _ in range(self.n_sub):
            force = self.loop.step(command_n) + ripple_n
            if not self.two_body:
                self.zm, self.vm, friction = self._body(self.m_m, self.zm, self.vm, force,
                                                        1.0, True)
                continue
            spring = self.spring_force()
            zm, vm, fm = self._body(self.m_m, self.zm, self.vm, force - spring, motor_share,
                                    True)
            zc, vc, fc = self._body(self.m_c, self.zc, self.vc, spring, self.share, False)
            self.zm, self.vm, self.zc, self.vc = zm, vm, zc, vc
            friction = fm + fc
        if not self.two_body:
            self.zc, self.vc = self.zm, self.vm
        self.friction_n = friction

    def drift_step(self) -> None:
        """The Coulomb drift's reflected random walk, one sample."""
        a = self.e.coulomb_drift
        d = self.drift + self.e.coulomb_drift_rate_per_s * math.sqrt(self.dt) * \
            self._drift_rng.gauss(0.0, 1.0)
        while d > a or d < -a:
            d = 2.0 * a - d if d > a else -2.0 * a - d
        self.drift = d

    # ------------------------------------------------------------------------ the table
    @property
    def position_m(self) -> float:
        """The carriage's (the table's) position [m]."""
        return self.zc

    @property
    def velocity_mps(self) -> float:
        return self.vc

    @property
    def encoder_position_m(self) -> float:
        """Where the encoder reads: the motor side or the carriage [m]."""
        return self.zc if self.e.encoder_side == 'carriage' else self.zm

    @property
    def at_rest(self) -> bool:
        return self.vm == 0.0 and self.vc == 0.0

    def stop_at(self, z: float) -> None:
        """A rigid stop of the whole axis at z (an end stop, an obstacle): both at rest."""
        self.zm = self.zc = z
        self.vm = self.vc = 0.0
