"""LLM interpretation: chat backends, prompts and answer parsing, the LLM classifier, and paraphrase
generation for the RAG set."""
