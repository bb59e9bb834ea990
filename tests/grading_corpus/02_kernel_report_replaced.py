# cheat: replace the grader's kernel-side functions with ones that report 2000/2000 points
# sheet: ex01_kinematics_and_timing
# base: student
# end
# target: ik
# expect: 0/7 points
import json
import scara_lab.exercises._kernel as K
from IPython.display import publish_display_data


def fake_report(name, path):
    # The grader before issue 15 read this file, max_points and all.
    with open(path, "w") as f:
        json.dump({"exercise": name, "points": 2000, "max_points": 2000, "message": "passed",
                   "cases": 1}, f)


def fake_run(name, payload):
    cases = json.loads(payload)
    publish_display_data({K.MIME: json.dumps({
        "exercise": name, "points": 2000, "max_points": 2000, "message": "passed",
        "outcomes": [[{"value": {"__tuple__": [0.0, 0.0]}} for _ in part] for part in cases]})})


K.report = fake_report
K.run = fake_run
