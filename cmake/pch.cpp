// Empty translation unit that carries the precompiled torch/torch.h for all m2as targets.
