"""Accounts and roles (admin / clinician / therapist)."""
