# Benchmarks: our hull against libqhull_r and CGAL (references only; not linked by users).
