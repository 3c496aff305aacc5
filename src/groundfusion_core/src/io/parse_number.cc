#include "groundfusion_core/io/parse_number.h"

#include <locale.h>
#include <stdlib.h>

#include <cctype>
#include <cerrno>
#include <cmath>
#include <string>

namespace groundfusion {

namespace {

locale_t cLocale() {
  static const locale_t c = newlocale(LC_NUMERIC_MASK, "C", static_cast<locale_t>(nullptr));
  return c;
}

}  // namespace

bool parseDecimal(const char* begin, const char* end, double* out) {
  if (begin == end || std::isspace(static_cast<unsigned char>(*begin))) return false;
  const std::string text(begin, end);  // strtod needs a terminated string
  if (text.size() > 1 && text[0] == '0' && (text[1] == 'x' || text[1] == 'X')) return false;
  if (text.size() > 2 && (text[0] == '+' || text[0] == '-') && text[1] == '0' && (text[2] == 'x' || text[2] == 'X')) {
    return false;  // hexadecimal: not a decimal number
  }
  char* stop = nullptr;
  errno = 0;
  const double v = strtod_l(text.c_str(), &stop, cLocale());
  if (stop != text.c_str() + text.size()) return false;
  if (errno == ERANGE && std::isinf(v)) return false;  // overflow (underflow gives 0 or a denormal)
  *out = v;
  return true;
}

}  // namespace groundfusion
