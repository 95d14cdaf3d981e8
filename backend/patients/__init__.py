"""Patients: pseudonymous code, anthropometrics, affected side, range-of-motion limits."""
