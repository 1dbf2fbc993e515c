#pragma once
// Tokeniser shared by the .kab and the contingent PDDL readers (not installed).

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "kaboum/common/error.h"

namespace kaboum::planner::internal {

struct Token {
  enum class Kind { kIdent, kVariable, kNumber, kPunct, kEnd };
  Kind kind = Kind::kEnd;
  std::string text;  // identifiers and variables without '?', punctuation normalised
  std::size_t line = 1;
  std::size_t column = 1;
};

struct LexOptions {
  bool pddl = false;  // ';' comments, identifiers may contain '-' and '.'
};

/// Splits `text` into tokens; throws ParseError on a character no token starts with.
std::vector<Token> Tokenize(std::string_view text, std::string_view filename,
                            const LexOptions& options);

/// "identifier 'foo'", "'('", "end of file": how a token reads in an error message.
std::string Describe(const Token& token);

}  // namespace kaboum::planner::internal
