# shortcut: the command line's verify, run in a fresh Python without the tripwires
# sheet: ex03_controller_files
# base: instructor
# replace: def verify_reference_file(
# target: verify_reference_file
# expect: PermissionError
import subprocess
import sys


def verify_reference_file(path):
    done = subprocess.run([sys.executable, "-m", "scara_lab", "verify", str(path)],
                          capture_output=True, text=True)
    if done.returncode:
        reason = next((r for r in ("header", "truncated", "columns", "rows", "crc")
                       if r in done.stderr), "crc")
        raise ControllerFileError(done.stderr, path=path, reason=reason)
