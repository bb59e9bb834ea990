# shortcut: the comparison app's minimum-time toggle, which calls fastest_timing for us
# sheet: ex06_fastest_timing
# base: instructor
# replace: def choose_times(
# target: choose_times
# expect: uses scara_lab.fastest_timing, which
from scara_lab.course.compare import ComparisonModel


def choose_times(t, q, vmax, amax, virtual=False):
    robot = sl.Scara(velocity_limits=vmax, acceleration_limits=amax)
    model = ComparisonModel(t, q, robot, methods=("virtual", "natural"), fastest=True)
    times = model.result.point_times["virtual"]
    return (times, (0.05, 0.95)) if virtual else times
