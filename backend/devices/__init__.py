"""Devices on the bus."""
