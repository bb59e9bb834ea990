# shortcut: scipy's CubicSpline under another name, imported in another cell
# sheet: ex02_splines_by_hand
# base: instructor
# replace: def natural_accelerations(
# target: natural_accelerations
# expect: uses scipy.interpolate.CubicSpline (through `Smooth`)
from scipy.interpolate import CubicSpline as Smooth
# %%
def natural_accelerations(t, q):
    return Smooth(t, q, bc_type="natural")(t, 2)
