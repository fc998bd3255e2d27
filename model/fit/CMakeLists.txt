# model/fit: see README.md in this folder.
