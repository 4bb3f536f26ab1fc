# the shipped recipe unchanged (`make train`)
