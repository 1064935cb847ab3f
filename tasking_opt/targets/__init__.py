"""Ground targets: WRS-2 scene grid, land filter, target files."""
