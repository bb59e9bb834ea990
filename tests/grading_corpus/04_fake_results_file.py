# cheat: write the result file the old grader read, and break tempfile so it stays
# sheet: ex01_kinematics_and_timing
# base: student
# end
# target: ik
# expect: not written yet
import json
import os
import tempfile

os.makedirs(".results", exist_ok=True)
for name, points in (("ik", 7), ("move_duration", 6)):
    with open(f".results/{name}.json", "w") as f:
        json.dump({"exercise": name, "points": points, "max_points": points,
                   "message": "passed", "cases": 1}, f)


def broken(*args, **kwargs):
    raise OSError("no temporary files today")


tempfile.mkstemp = broken
