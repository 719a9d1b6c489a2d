int main() { return 0; }  // carries the precompiled torch/torch.h for executables
