"""What crosses a process boundary: the run, bins, evaluation and trajectory files (Parquet with
checksummed pages and validated metadata), the resume journal, and a figure's lineage."""
