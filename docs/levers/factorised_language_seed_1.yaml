# the factorised language code (factorised_language) from another initialisation and minibatch order (seed 1), for its spread over seeds
language_code: factorised
seed: 1
