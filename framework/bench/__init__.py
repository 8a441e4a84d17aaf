"""Benchmarks: speed against Pinocchio's ABA, and scaling with the number of joints."""
