"""Retrieval: the RAG dataset and its templates, the MiniLM embedders and the FAISS index over the set."""
