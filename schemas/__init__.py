"""Wire types (pydantic v2) of the grasp-society API and CLI; no numpy, no Pinocchio."""
