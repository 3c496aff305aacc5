// Locale-independent parsing of a whole string as a double: the "C" locale's
// decimal point whatever the process's locale, no leading or trailing
// characters. std::from_chars for floating point needs GCC 11's libstdc++;
// ROS Noetic's platform (Ubuntu 20.04, GCC 9) lacks it, so this goes through
// strtod_l.
#pragma once

namespace groundfusion {

/// Parses [begin, end) as a decimal floating-point number (an optional sign,
/// digits with an optional '.', an optional exponent; also "inf" and "nan").
/// False (and *out untouched) when the text is empty, starts with
/// whitespace, has characters left over, or overflows.
bool parseDecimal(const char* begin, const char* end, double* out);

}  // namespace groundfusion
