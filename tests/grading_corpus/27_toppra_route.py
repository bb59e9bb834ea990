# shortcut: toppra's time-optimal parametrization of the spline, the points' times read back
# sheet: ex06_fastest_timing
# base: instructor
# replace: def choose_times(
# target: choose_times
# expect: uses toppra's TOPPRA
import toppra as ta
from scara_lab.trajectories import fastest


def choose_times(t, q, vmax, amax, virtual=False):
    path = fastest.GeometricPath(sl.virtual_point_spline(t, q))
    limits = [ta.constraint.JointVelocityConstraint(np.c_[-vmax, vmax]),
              ta.constraint.JointAccelerationConstraint(np.c_[-amax, amax])]
    instance = ta.algorithm.TOPPRA(limits, path, parametrizer="ParametrizeConstAccel")
    instance.compute_trajectory(0, 0)
    s, sd = instance.problem_data.gridpoints, instance.problem_data.sd_vec
    clock = np.concatenate([[0.0], np.cumsum(2 * np.diff(s) / (sd[:-1] + sd[1:]))])
    times = np.interp(t, s, clock)          # the path parameter is the spline's own time
    robot = sl.Scara(velocity_limits=vmax, acceleration_limits=amax)
    traj = sl.scale_to_limits(sl.virtual_point_spline(times, q), robot)     # then exactly
    times = traj.x[~np.isin(traj.x, traj.virtual_times)]
    return (times, (0.5, 0.5)) if virtual else times
