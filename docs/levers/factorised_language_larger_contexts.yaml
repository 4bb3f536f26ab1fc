# the factorised language code (factorised_language) with larger context layers (240 fast, 100 slow units): the two levers that fitted the trained motions closest, together
language_code: factorised
n_fast: 240
n_slow: 100
