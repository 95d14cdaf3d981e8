"""The controller catalogue (the registry of control laws, as the API shows it)."""
