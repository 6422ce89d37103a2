"""The viser operator GUI."""
