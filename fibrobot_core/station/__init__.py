"""The station: one Qt-free object behind the GUI, CLI and scripts."""
