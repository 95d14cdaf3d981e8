"""Presets: a patient's saved controller parameters under a name, versioned (a change appends a version)."""
