"""Live session streaming to browsers."""
