"""Tests of `smarthand.learning` (a package, so that its module names do not collide with tests/kinematics/ik)."""
