"""One-to-one matching on the ground plane (metres): strict matching, candidate buckets, the assignment solver, incremental matching of large components."""
