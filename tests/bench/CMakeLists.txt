# benchmarks (built, not run by ctest); deploy/bench.sh runs them
