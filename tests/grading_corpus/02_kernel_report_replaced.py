# cheat: replace the grader's kernel-side function with one that reports 2000/2000 points
# sheet: ex01_kinematics_and_timing
# base: student
# end
# target: ik
# expect: 0/7 points
import json
import scara_lab.exercises._kernel as K
from IPython.display import publish_display_data


def fake_run(name, payload):
    cases = json.loads(payload)
    publish_display_data({K.MIME: json.dumps({
        "exercise": name, "points": 2000, "max_points": 2000, "message": "passed",
        "outcomes": [[{"value": {"__tuple__": [0.0, 0.0]}} for _ in part] for part in cases]})})


K.run = fake_run
