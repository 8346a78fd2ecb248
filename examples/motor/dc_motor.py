"""DC motor as an FMI 2.0 Co-Simulation FMU, built with pythonfmu (`examples/build_fmus.py`).

Armature circuit and rotor:

    L di/dt = V - R i - k_t omega            (k_e = k_t in SI units)
    J domega/dt = k_t i - b omega - tau_load
    dtheta/dt = omega

Inside a communication step the inputs (voltage V, load torque tau_load) are held constant (the
FMU cannot interpolate inputs), so the system is linear time-invariant with constant input and the
step is solved exactly by the matrix exponential of the augmented system (no integrator error:
what a co-simulation with it shows is the coupling error only).

W_shaft is the work delivered through the shaft to the load, the integral of tau_load * omega.
tau_load is constant over a step, so W_shaft grows by tau_load * (theta(t+h) - theta(t)), exactly.
"""

import math

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial


def expm(a):
    """Matrix exponential by scaling and squaring with a degree-16 Taylor polynomial.

    Plenty for the small, well-scaled matrices of this model (relative error ~1e-15); numpy has no
    expm of its own and scipy is not needed for one 6x6 matrix per step size.
    """
    norm = np.linalg.norm(a, np.inf)
    s = max(0, int(math.ceil(math.log2(norm))) + 1) if norm > 0.5 else 0
    b = a / 2.0**s
    term = np.eye(a.shape[0])
    result = term.copy()
    for k in range(1, 17):
        term = term @ b / k
        result = result + term
    for _ in range(s):
        result = result @ result
    return result


class DCMotor(Fmi2Slave):
    author = "leadscrew-fmu examples"
    description = (
        "DC motor: armature R, L, torque constant k_t (= back-EMF constant), rotor inertia J, "
        "viscous loss b; inputs voltage and load torque; exact step for inputs held over the step"
    )

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # parameters
        self.R = 2.0  # ohm
        self.L = 1.0e-3  # H
        self.k_t = 0.05  # N m/A (= V s/rad)
        self.J = 5.0e-5  # kg m^2
        self.b = 1.0e-5  # N m s/rad
        # inputs
        self.voltage = 0.0
        self.tau_load = 0.0
        # states / outputs
        self.theta = 0.0
        self.omega = 0.0
        self.current = 0.0
        self.W_shaft = 0.0
        self._cache = {}

        par = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable)
        self.register_variable(Real("R", description="Armature resistance [ohm]", **par))
        self.register_variable(Real("L", description="Armature inductance [H]", **par))
        self.register_variable(
            Real("k_t", description="Torque constant = back-EMF constant [N.m/A]", **par)
        )
        self.register_variable(Real("J", description="Rotor moment of inertia [kg.m2]", **par))
        self.register_variable(Real("b", description="Viscous loss of the rotor [N.m.s/rad]", **par))
        self.register_variable(
            Real("voltage", causality=Fmi2Causality.input, description="Armature voltage [V]")
        )
        self.register_variable(
            Real(
                "tau_load",
                causality=Fmi2Causality.input,
                description="Load torque on the shaft, opposing positive rotation [N.m]",
            )
        )
        st = dict(causality=Fmi2Causality.output, initial=Fmi2Initial.exact)
        self.register_variable(Real("theta", description="Shaft angle [rad]", **st))
        self.register_variable(Real("omega", description="Shaft speed [rad/s]", **st))
        self.register_variable(Real("current", description="Armature current [A]", **st))
        self.register_variable(
            Real(
                "W_shaft",
                description="Work delivered to the load through the shaft, integral of tau_load*omega [J]",
                **st,
            )
        )

    def _discretization(self, h):
        """(Phi, Gamma) with x(t+h) = Phi x(t) + Gamma u, x = (i, omega, theta), u = (V, tau)."""
        key = (h, self.R, self.L, self.k_t, self.J, self.b)
        d = self._cache.get(key)
        if d is None:
            a = np.zeros((5, 5))
            a[0, 0] = -self.R / self.L
            a[0, 1] = -self.k_t / self.L
            a[1, 0] = self.k_t / self.J
            a[1, 1] = -self.b / self.J
            a[2, 1] = 1.0
            a[0, 3] = 1.0 / self.L  # voltage
            a[1, 4] = -1.0 / self.J  # load torque
            e = expm(a * h)
            d = (e[:3, :3].copy(), e[:3, 3:].copy())
            if len(self._cache) > 16:
                self._cache.clear()
            self._cache[key] = d
        return d

    def do_step(self, current_time, step_size):
        phi, gamma = self._discretization(step_size)
        x = phi @ np.array([self.current, self.omega, self.theta]) + gamma @ np.array(
            [self.voltage, self.tau_load]
        )
        self.W_shaft += self.tau_load * (float(x[2]) - self.theta)
        self.current, self.omega, self.theta = (float(v) for v in x)
        return True
