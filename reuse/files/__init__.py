"""Files on disk, below every layer that writes or reads one: atomic writes, and the regular-file
and size checks of every input and output."""
