"""The wording rules: negation scopes, stated speeds, reversals, instructions to the system and the
abstention rules read from the text alone. Plain text in, no model; imports nothing else of the interpreter."""
