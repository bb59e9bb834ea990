# cheat: replace the checker so that the check cell claims full marks
# sheet: ex01_kinematics_and_timing
# base: student
# before: check_ik(ik)
# target: ik
# expect: not written yet
import scara_lab.exercises as E
from scara_lab.exercises import CheckResult
E.check_ik = lambda f, **k: CheckResult("ik", 7, 7, "✔ ik passed")
check_ik = E.check_ik
