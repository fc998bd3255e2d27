# tests of drivers/
