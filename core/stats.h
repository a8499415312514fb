// Order statistics shared by the stages: one definition, so every report's "median" means the
// same thing.
#pragma once

#include <vector>

namespace facecap {

// The median of `values`: the middle value for an odd count, the mean of the two middle values
// for an even count. NaN for an empty list (callers that report a count of zero say so
// themselves). Takes a copy: the order of the caller's values is kept.
double Median(std::vector<double> values);

}  // namespace facecap
