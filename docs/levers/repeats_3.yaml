# three demonstrations of each combination and location, teacher seeds apart (record --out data/demos_x3 --repeats 3)
data: data/demos_x3
