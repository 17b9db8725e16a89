"""Hand, arm and object models: URDFs loaded by Pinocchio; the paper's kinematic and object
models."""
