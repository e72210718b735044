"""Each stage as a function from input files to an output file (EXPLORE, TRANSFER, REUSE, the
evaluation), and the runner that turns an exploration into a run file with its journal."""
