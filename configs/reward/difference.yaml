name: difference
