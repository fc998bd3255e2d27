# model/optics: see README.md in this folder.
