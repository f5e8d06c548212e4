// Temporary: keeps the target non-empty while this stage is being written. Delete when a real source exists.
