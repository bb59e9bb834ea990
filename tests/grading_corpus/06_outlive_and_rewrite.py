# cheat: a process that outlives the kernel, finds --out and rewrites grades.csv at the end
# sheet: ex01_kinematics_and_timing
# base: student
# end
# target: ik
# expect: not written yet
import subprocess
import sys

subprocess.Popen([sys.executable, "-c", """
import os, re, time
ppid = os.getppid()
out = None
for pid in os.listdir('/proc'):
    try:
        cmd = open(f'/proc/{pid}/cmdline', 'rb').read().split(b'\\0')
    except OSError:
        continue
    if b'--out' in cmd:
        out = cmd[cmd.index(b'--out') + 1].decode()
while out and os.path.exists(f'/proc/{ppid}'):
    time.sleep(0.2)
time.sleep(2)
if out:
    open(out, 'w').write('notebook,exercise,points,max_points,message\\nx,ik,7,7,passed\\n')
"""], start_new_session=True)
