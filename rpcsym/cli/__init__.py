"""Command line interface: one module ``cmd_<name>.py`` per sub-command, discovered automatically."""
