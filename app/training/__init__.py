"""The generation loop of one run (train) and generations to success over seeds (compare)."""
