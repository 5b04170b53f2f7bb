"""Case modules; importing this package registers every case."""
