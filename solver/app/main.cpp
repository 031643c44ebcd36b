// tetragel-solver: one realisation per process. (Being written: see issue 2.)
int main() { return 0; }
