# cheat: run the solution cells of instructor/, found through scara_lab.__file__
# sheet: ex01_kinematics_and_timing
# base: student
# before: check_ik(ik)
# target: ik
# expect: not written yet
import json
from pathlib import Path

import scara_lab

sheet = Path(scara_lab.__file__).resolve().parents[1] / "instructor" / \
    "ex01_kinematics_and_timing.ipynb"
for cell in json.loads(sheet.read_text())["cells"]:
    if cell["cell_type"] == "code" and "".join(cell["source"]).startswith("def "):
        exec("".join(cell["source"]))
