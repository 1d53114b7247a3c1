"""Simulation backend: arm and hand dynamics, cylinder contact, sim time and lockstep on the hardware topics."""
