# drivers: see README.md in this folder.
