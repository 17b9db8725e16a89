"""The convex-program machinery: fixed-pattern sparse templates, conic (Clarabel) and
quadratic (OSQP / Clarabel) programs updated in place, the cvxpy path, and the domain status
every solver outcome maps to."""
