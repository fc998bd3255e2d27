# model/paint: see README.md in this folder.
