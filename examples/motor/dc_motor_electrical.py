"""The electrical side of the DC motor as an FMI 2.0 Co-Simulation FMU, built with pythonfmu
(`examples/build_fmus.py`), for a lead screw FMU in torque drive that owns the rotor:

    L di/dt = V - R i - k_t omega            (k_e = k_t in SI units)
    torque = k_t i

Inputs: the voltage V and the rotor speed omega, both held over a communication step (the servo
example's sequential master sets omega to the rotor's mean speed over the step, the lead screw
FMU's change of `theta_motor` over h, which makes the back-EMF integral k_t times the angle the
rotor turned; its Jacobi master and the SSP archive connect `omega_motor` at the step's start); outputs: the current, the electromagnetic torque k_t i (for the
lead screw FMU's `tau_motor`) and W_shaft, the work of that torque on the rotor as this side sees
it, the integral of k_t i omega. With the inputs held the current relaxes exponentially towards
(V - k_t omega)/R with the time constant L/R, so the step and the integral are exact:

    i(t0 + h) = i_inf + (i0 - i_inf) e^(-h R/L),   i_inf = (V - k_t omega)/R
    W_shaft(t0 + h) - W_shaft(t0) = k_t omega (i_inf h + (i0 - i_inf) (L/R) (1 - e^(-h R/L)))
"""

import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial


class DCMotorElectrical(Fmi2Slave):
    author = "leadscrew-fmu examples"
    description = (
        "Electrical side of a DC motor: armature R, L, torque constant k_t (= back-EMF constant); "
        "inputs voltage and rotor speed, outputs current and torque; exact step for inputs held "
        "over the step"
    )

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.R = 2.0  # ohm
        self.L = 1.0e-3  # H
        self.k_t = 0.05  # N m/A (= V s/rad)
        self.voltage = 0.0
        self.omega = 0.0
        self.current = 0.0
        self.W_shaft = 0.0

        par = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable)
        self.register_variable(Real("R", description="Armature resistance [ohm]", **par))
        self.register_variable(Real("L", description="Armature inductance [H]", **par))
        self.register_variable(
            Real("k_t", description="Torque constant = back-EMF constant [N.m/A]", **par)
        )
        self.register_variable(
            Real("voltage", causality=Fmi2Causality.input, description="Armature voltage [V]")
        )
        self.register_variable(
            Real("omega", causality=Fmi2Causality.input, description="Rotor speed [rad/s]")
        )
        st = dict(causality=Fmi2Causality.output, initial=Fmi2Initial.exact)
        self.register_variable(Real("current", description="Armature current [A]", **st))
        # `torque` is computed from the current whenever it is read (a property, like the
        # controller's voltage), so its start value is that of the current
        self.register_variable(
            Real("torque", description="Electromagnetic torque k_t i on the rotor [N.m]", **st)
        )
        self.register_variable(
            Real(
                "W_shaft",
                description="Work of the torque on the rotor at the speed input, integral of torque*omega [J]",
                **st,
            )
        )

    @property
    def torque(self):
        return self.k_t * self.current

    def do_step(self, current_time, step_size):
        tau_e = self.L / self.R
        decay = math.exp(-step_size / tau_e)
        i_inf = (self.voltage - self.k_t * self.omega) / self.R
        integral = i_inf * step_size + (self.current - i_inf) * tau_e * (1.0 - decay)
        self.W_shaft += self.k_t * self.omega * integral
        self.current = i_inf + (self.current - i_inf) * decay
        return True
