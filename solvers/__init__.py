"""solvers layer of grasp-society."""
