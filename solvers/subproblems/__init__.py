"""The planner's convex subproblems (capability, task error, grasp forces, migration, hand
step, differential IK), each on one ``Subproblem`` base, and the contact systems they take."""
