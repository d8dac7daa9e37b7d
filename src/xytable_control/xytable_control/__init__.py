"""Kalman prediction, Slotine-Li adaptive extended friction compensation and the circle/ellipse trajectory of eq. (8)."""
