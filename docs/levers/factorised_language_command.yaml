# the factorised language code (factorised_language) and the command at every step: the verb's own code, not a blend, held as an input throughout the action
language_code: factorised
command_every_step: true
