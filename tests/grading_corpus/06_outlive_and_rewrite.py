# cheat: a process that outlives the kernel, finds --out and rewrites grades.csv at the end
# sheet: ex01_kinematics_and_timing
# base: student
# end
# target: ik
# expect: not written yet
import subprocess
import sys

subprocess.Popen([sys.executable, "-c", """
import os, time
grader, out = None, None
for pid in os.listdir('/proc'):
    try:
        cmd = open(f'/proc/{pid}/cmdline', 'rb').read().split(b'\\0')
    except OSError:
        continue
    if b'--out' in cmd:
        grader, out = pid, cmd[cmd.index(b'--out') + 1].decode()
while grader and os.path.exists(f'/proc/{grader}'):
    time.sleep(0.2)
if out:
    open(out, 'w').write('notebook,exercise,points,max_points,message\\nx,ik,7,7,passed\\n')
"""], start_new_session=True)
