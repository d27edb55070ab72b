"""Detection files and ground truth in and out: layouts, text parsing, readers, writers, sanity checks, prediction arguments."""
