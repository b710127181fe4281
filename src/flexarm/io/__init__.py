"""flexarm.io: scenario files (:mod:`.scenario`), result files with provenance (:mod:`.results`)."""
