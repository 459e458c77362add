"""The single ``objnav`` command."""
