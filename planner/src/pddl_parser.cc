#include "kaboum/planner/language.h"

namespace kaboum::planner {

Task ParseContingentPddl(std::string_view, std::string_view domain_filename, std::string_view,
                         std::string_view, std::string_view, std::string_view) {
  throw ParseError({std::string(domain_filename), 1, 1},
                   "unsupported construct: the contingent PDDL front end is not built yet");
}

}  // namespace kaboum::planner
