# no callbacks (e.g. callbacks=none in quick benchmarks)
