"""Digital PID position controller of a servo axis as an FMI 2.0 Co-Simulation FMU (pythonfmu).

Reference: a ramp of the motor angle at the speed set-point `omega_set` from `t_start` until the
move `theta_move` is done, then a hold:

    theta_ref(t) = omega_set * clamp(t - t_start, 0, theta_move / omega_set)

Control law, sampled at every communication point (a digital controller whose sampling period is
the communication step), with speed feed-forward through the motor's back-EMF constant:

    e = theta_ref - theta_m
    voltage = sat( Kp e + Ki z + Kd (omega_ref - omega_m) + K_ff omega_ref , +-V_max )
    z += e h in do_step (forward Euler), frozen while the output saturates (anti-windup)

`voltage` depends on the inputs at the same instant (direct feedthrough): set theta_m and omega_m,
then read voltage, then step.
"""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial


class ServoController(Fmi2Slave):
    author = "leadscrew-fmu examples"
    description = "PID position controller with a ramp reference (speed set-point, move length)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.omega_set = 1.0  # rad/s
        self.theta_move = 1.0  # rad
        self.t_start = 0.05  # s
        self.Kp = 20.0  # V/rad
        self.Ki = 200.0  # V/(rad s)
        self.Kd = 0.5  # V s/rad
        self.K_ff = 0.05  # V s/rad
        self.V_max = 24.0  # V
        self.theta_m = 0.0
        self.omega_m = 0.0
        self.z = 0.0
        self.time = 0.0

        par = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable)
        self.register_variable(
            Real("omega_set", description="Speed set-point of the move (motor side) [rad/s]", **par)
        )
        self.register_variable(Real("theta_move", description="Length of the move [rad]", **par))
        self.register_variable(Real("t_start", description="Start of the move [s]", **par))
        self.register_variable(Real("Kp", description="Proportional gain [V/rad]", **par))
        self.register_variable(Real("Ki", description="Integral gain [V/(rad.s)]", **par))
        self.register_variable(Real("Kd", description="Derivative (speed) gain [V.s/rad]", **par))
        self.register_variable(Real("K_ff", description="Speed feed-forward [V.s/rad]", **par))
        self.register_variable(Real("V_max", description="Voltage limit [V]", **par))
        inp = dict(causality=Fmi2Causality.input)
        self.register_variable(Real("theta_m", description="Measured motor angle [rad]", **inp))
        self.register_variable(Real("omega_m", description="Measured motor speed [rad/s]", **inp))
        # initial = exact: the start values are the values at t = 0 with zero inputs (pythonfmu
        # writes no InitialUnknowns, which "calculated" outputs would need); `voltage` is
        # computed from the current inputs whenever it is read.
        out = dict(causality=Fmi2Causality.output, initial=Fmi2Initial.exact)
        self.register_variable(Real("voltage", description="Voltage command [V]", **out))
        self.register_variable(Real("theta_ref", description="Reference angle [rad]", **out))
        self.register_variable(Real("omega_ref", description="Reference speed [rad/s]", **out))

    def setup_experiment(self, start_time, stop_time, tolerance):
        self.time = start_time

    # The reference and the command at the current time and inputs (direct feedthrough).
    def _tau(self):
        t_move = self.theta_move / self.omega_set if self.omega_set > 0 else 0.0
        return min(max(self.time - self.t_start, 0.0), t_move), t_move

    @property
    def theta_ref(self):
        return self.omega_set * self._tau()[0]

    @property
    def omega_ref(self):
        tau, t_move = self._tau()
        moving = self.time >= self.t_start and tau < t_move
        return self.omega_set if moving else 0.0

    def _unsaturated(self):
        e = self.theta_ref - self.theta_m
        w = self.omega_ref
        return self.Kp * e + self.Ki * self.z + self.Kd * (w - self.omega_m) + self.K_ff * w

    @property
    def voltage(self):
        return max(-self.V_max, min(self.V_max, self._unsaturated()))

    def do_step(self, current_time, step_size):
        self.time = current_time
        if abs(self._unsaturated()) < self.V_max:
            self.z += (self.theta_ref - self.theta_m) * step_size
        self.time = current_time + step_size
        return True
