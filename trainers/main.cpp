// The `m2as` command (placeholder while the trainers land).
#include <cstdio>
int main() { std::puts("m2as"); return 0; }
