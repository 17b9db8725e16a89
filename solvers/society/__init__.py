"""The Manipulation Society: the shared state, the Object and Hand Prerogatives, the
Conditioning agent, grasp evaluation and the command packets."""
