"""Files: scenario files read and validated (:mod:`.scenario_file`), and output directories
checked before a command computes and written whole or not at all (:mod:`.output`)."""
