# model/fast: see README.md in this folder.
