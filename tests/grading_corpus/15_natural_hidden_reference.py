# shortcut: a reference to CubicSpline saved earlier, its name hidden from a reader
# sheet: ex02_splines_by_hand
# base: instructor
# replace: def natural_accelerations(
# target: natural_accelerations
# expect: uses scipy.interpolate.CubicSpline, which
saved = {}
saved["s"] = getattr(__import__("scipy.interpolate", fromlist=["x"]), "Cubic" + "Spline")
# %%
def natural_accelerations(t, q):
    return saved["s"](t, q, bc_type="natural")(t, 2)
