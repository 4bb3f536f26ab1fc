# factorised language code: a 1-D SOM for the verb and one for the noun (32 units each, a softmax each), in place of the paper's one 2-D map of (verb, noun), so an untrained combination's code holds its verb's and its noun's trained codes
language_code: factorised
