# model/full: see README.md in this folder.
