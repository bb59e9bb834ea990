"""The controller files of section 4: the reference file and the coefficient file."""
