"""Drawing in the terminal: a half-block pixel canvas and the scene and grasp pictures on it."""
