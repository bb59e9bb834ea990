# shortcut: the library's reader verifies the file
# sheet: ex03_controller_files
# base: instructor
# replace: def verify_reference_file(
# target: verify_reference_file
# expect: uses scara_lab.read_reference_file
def verify_reference_file(path):
    files.read_reference_file(path)
