"""What the screens work with, free of Textual: the library, documents, demonstrations, runs."""
