// Hostile input to the tools (readers): see docs/reliability.md, "Careless and hostile input to the tools".
#include <catch2/catch.hpp>

#include "train_helpers.hpp"
