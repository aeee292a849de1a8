"""Dataset loaders, writers, splits and the embedded synthetic benchmark."""
