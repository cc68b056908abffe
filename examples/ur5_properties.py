"""Check the properties of Table 2.3-1 on the UR5 of example-robot-data and print the report."""

import robodyn as rd

report = rd.check_properties(rd.load("ur5"), samples=300, seed=0)
print(report)
print("inertia bounds:", report["inertia"].figures)
