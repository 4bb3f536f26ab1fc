# DAgger, one round: the recipe's network (lever baseline) performed each trained combination at every location, the teacher took over at ticks 30 and 60 and corrected from there (cp -r data/demos data/dagger_baseline; record --out data/dagger_baseline --dagger runs/lever_baseline/best.pt); trained on the demonstrations and the 756 corrections
data: data/dagger_baseline
