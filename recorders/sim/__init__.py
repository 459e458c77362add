"""The simulated apartment: scene files, PyBullet world, robot and the closed-loop episode runner."""
