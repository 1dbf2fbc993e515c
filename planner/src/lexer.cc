#include <cctype>

#include "lexer_internal.h"

namespace kaboum::planner::internal {

namespace {
bool IsIdentStart(unsigned char c) { return std::isalpha(c) || c == '_'; }
bool IsIdentChar(unsigned char c) { return std::isalnum(c) || c == '_'; }
}  // namespace

std::string Describe(const Token& token) {
  switch (token.kind) {
    case Token::Kind::kIdent:
      return "identifier '" + token.text + "'";
    case Token::Kind::kVariable:
      return "variable '?" + token.text + "'";
    case Token::Kind::kNumber:
      return "number '" + token.text + "'";
    case Token::Kind::kPunct:
      return "'" + token.text + "'";
    case Token::Kind::kEnd:
      return "end of file";
  }
  return "?";
}

std::vector<Token> Tokenize(std::string_view text, std::string_view filename,
                            const LexOptions& options) {
  std::vector<Token> out;
  std::size_t i = 0, line = 1, col = 1;
  const auto advance = [&](std::size_t n) {
    for (std::size_t k = 0; k < n && i < text.size(); ++k, ++i) {
      if (text[i] == '\n') {
        ++line;
        col = 1;
      } else if ((static_cast<unsigned char>(text[i]) & 0xC0) != 0x80) {
        ++col;  // count code points, not UTF-8 continuation bytes
      }
    }
  };
  const auto starts = [&](std::string_view s) { return text.substr(i, s.size()) == s; };
  while (i < text.size()) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (std::isspace(c)) {
      advance(1);
      continue;
    }
    if (c == '#' || c == ';' || starts("//")) {
      if (c == ';' && !options.pddl) {
        // ';' is a comment in PDDL; in .kab it is not a token at all.
      } else {
        while (i < text.size() && text[i] != '\n') advance(1);
        continue;
      }
    }
    Token tok;
    tok.line = line;
    tok.column = col;
    const auto punct = [&](std::string normal, std::size_t bytes) {
      tok.kind = Token::Kind::kPunct;
      tok.text = std::move(normal);
      advance(bytes);
      out.push_back(tok);
    };
    // The paper's notation, as UTF-8 and as the LaTeX left over in transcriptions.
    if (starts("\xC2\xAC")) { punct("!", 2); continue; }           // ¬
    if (starts("\xE2\x88\xA7")) { punct("&", 3); continue; }       // ∧
    if (starts("\xE2\x88\xA8")) { punct("|", 3); continue; }       // ∨
    if (starts("\xE2\x89\xA0")) { punct("!=", 3); continue; }      // ≠
    if (starts("\xE2\x87\x92") || starts("\xE2\x86\x92")) { punct("=>", 3); continue; }  // ⇒ →
    if (starts("\\neg")) { punct("!", 4); continue; }
    if (starts("\\&")) { punct("&", 2); continue; }
    if (starts("!=")) { punct("!=", 2); continue; }
    if (starts("=>")) { punct("=>", 2); continue; }
    if (std::string_view("()[],:&|!=*<-").find(static_cast<char>(c)) != std::string_view::npos &&
        !(c == '-' && options.pddl)) {
      punct(std::string(1, static_cast<char>(c)), 1);
      continue;
    }
    if (c == '?') {
      advance(1);
      if (i >= text.size() || !IsIdentStart(static_cast<unsigned char>(text[i])))
        throw ParseError({std::string(filename), tok.line, tok.column},
                         "expected a variable name after '?'");
      tok.kind = Token::Kind::kVariable;
      while (i < text.size() &&
             (IsIdentChar(static_cast<unsigned char>(text[i])) ||
              (text[i] == '-' && i + 1 < text.size() &&
               IsIdentChar(static_cast<unsigned char>(text[i + 1])))))
        tok.text += text[i], advance(1);
      out.push_back(tok);
      continue;
    }
    if (std::isdigit(c) && !options.pddl) {
      tok.kind = Token::Kind::kNumber;
      while (i < text.size() && (std::isalnum(static_cast<unsigned char>(text[i])) || text[i] == '.'))
        tok.text += text[i], advance(1);
      out.push_back(tok);
      continue;
    }
    if (IsIdentStart(c) || (options.pddl && (std::isdigit(c) || c == '-'))) {
      tok.kind = Token::Kind::kIdent;
      while (i < text.size()) {
        const unsigned char d = static_cast<unsigned char>(text[i]);
        const bool inner_dash = d == '-' && i + 1 < text.size() &&
                                IsIdentChar(static_cast<unsigned char>(text[i + 1]));
        if (IsIdentChar(d) || inner_dash || (options.pddl && (d == '-' || d == '.'))) {
          tok.text += static_cast<char>(d);
          advance(1);
        } else {
          break;
        }
      }
      out.push_back(tok);
      continue;
    }
    if (options.pddl && c == ':') {
      punct(":", 1);
      continue;
    }
    std::string shown = c >= 0x20 && c < 0x7f ? std::string(1, static_cast<char>(c))
                                              : "\\x" + std::to_string(static_cast<int>(c));
    throw ParseError({std::string(filename), tok.line, tok.column},
                     "unexpected character '" + shown + "'");
  }
  Token end;
  end.kind = Token::Kind::kEnd;
  end.line = line;
  end.column = col;
  out.push_back(end);
  return out;
}

}  // namespace kaboum::planner::internal
