"""The 3D view (viser), served and proxied by the backend."""
