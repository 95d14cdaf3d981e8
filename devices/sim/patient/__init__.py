"""The virtual patient parts shared by every simulator (SCIENCE.md §6): impairment profiles and behaviour
schedules (``profiles``), and raw sEMG synthesis (``emg``). Each simulator adds its own arms and task."""
