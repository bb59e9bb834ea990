"""The robot's side of section 4: TFTP transfer, the simulated SCARA and its controller."""
