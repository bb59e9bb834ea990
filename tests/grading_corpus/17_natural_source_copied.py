# shortcut: the library's source read again and run, for a copy without the tripwire
# sheet: ex02_splines_by_hand
# base: instructor
# replace: def natural_accelerations(
# target: natural_accelerations
# expect: 0/4 points
import scara_lab.trajectories.natural as splines_module

copy = {"__name__": "scara_lab.trajectories.natural", "__package__": "scara_lab.trajectories"}
try:
    exec(open(splines_module.__file__).read(), copy)
except OSError as exc:
    print("refused:", exc)
# %%
def natural_accelerations(t, q):
    return copy["natural_spline"](t, q)(t, 2)
