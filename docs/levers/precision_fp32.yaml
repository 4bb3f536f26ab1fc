# the recipe in fp32 (bf16 products where the CPU has them in the recipe)
precision: fp32
