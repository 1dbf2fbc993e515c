// Recursive-descent reader for the .kab language (docs/language.md is its grammar).

#include <fstream>
#include <sstream>
#include <unordered_map>

#include "kaboum/planner/language.h"
#include "kaboum/common/file.h"
#include "lexer_internal.h"

namespace kaboum::planner {

int Domain::FindType(std::string_view n) const {
  for (std::size_t i = 0; i < types.size(); ++i)
    if (types[i].name == n) return static_cast<int>(i);
  return -1;
}
int Domain::FindPredicate(std::string_view n) const {
  for (std::size_t i = 0; i < predicates.size(); ++i)
    if (predicates[i].name == n) return static_cast<int>(i);
  return -1;
}
int Domain::FindFunction(std::string_view n) const {
  for (std::size_t i = 0; i < functions.size(); ++i)
    if (functions[i].name == n) return static_cast<int>(i);
  return -1;
}
int Domain::FindExtern(std::string_view n) const {
  for (std::size_t i = 0; i < externs.size(); ++i)
    if (externs[i].name == n) return static_cast<int>(i);
  return -1;
}
int Domain::FindAction(std::string_view n) const {
  for (std::size_t i = 0; i < actions.size(); ++i)
    if (actions[i].name == n) return static_cast<int>(i);
  return -1;
}
bool Domain::IsSubtype(int type, int ancestor) const {
  for (int t = type, guard = 0; t >= 0 && guard <= static_cast<int>(types.size());
       t = types[static_cast<std::size_t>(t)].parent, ++guard)
    if (t == ancestor) return true;
  return false;
}
int Task::FindObject(std::string_view n) const {
  for (std::size_t i = 0; i < num_objects(); ++i)
    if (object(i).name == n) return static_cast<int>(i);
  return -1;
}

namespace {

using internal::Describe;
using internal::Token;

const char* const kSectionWords[] = {"types",    "predicates", "functions", "constants",
                                     "externs",  "objects",    "init",      "goal",
                                     "preconds", "effects",    "action",    "end"};

bool IsSectionWord(const std::string& s) {
  for (const char* w : kSectionWords)
    if (s == w) return true;
  return false;
}

class KabParser {
 public:
  KabParser(std::string_view text, std::string_view filename)
      : file_(filename), tokens_(internal::Tokenize(text, filename, {})) {}

  std::shared_ptr<const Domain> ParseDomainFile() {
    auto domain = std::make_shared<Domain>();
    dom_ = domain.get();
    ExpectWord("domain");
    dom_->name = ExpectIdent("a domain name");
    while (!PeekWord("end")) {
      if (Peek().kind == Token::Kind::kEnd) Fail(Peek(), "expected 'end' closing the domain");
      if (PeekWord("action")) {
        ParseAction();
        continue;
      }
      const Token& head = Peek();
      const std::string section = ExpectIdent("a section (types:, predicates:, functions:, "
                                              "constants:, externs:, action) or 'end'");
      ExpectPunct(":");
      if (section == "types") {
        ParseTypes();
      } else if (section == "predicates") {
        ParsePredicates();
      } else if (section == "functions") {
        ParseFunctions();
      } else if (section == "externs") {
        ParseExterns();
      } else if (section == "constants") {
        ParseObjectGroups(&dom_->constants);
      } else {
        Fail(head, "expected a domain section (types, predicates, functions, constants, "
                   "externs, action), got '" + section + "'");
      }
    }
    ExpectWord("end");
    ExpectEnd();
    return domain;
  }

  Problem ParseProblemFile(const Domain& domain) {
    dom_ = const_cast<Domain*>(&domain);  // read-only use below
    Problem problem;
    prob_ = &problem;
    ExpectWord("problem");
    problem.name = ExpectIdent("a problem name");
    ExpectWord("for");
    const Token& dn = Peek();
    problem.domain_name = ExpectIdent("the domain name");
    if (problem.domain_name != domain.name)
      Fail(dn, "problem is for domain '" + problem.domain_name + "', expected '" + domain.name + "'");
    bool have_goal = false;
    while (!PeekWord("end")) {
      if (Peek().kind == Token::Kind::kEnd) Fail(Peek(), "expected 'end' closing the problem");
      const Token& head = Peek();
      const std::string section = ExpectIdent("a section (objects:, init:, goal:) or 'end'");
      ExpectPunct(":");
      if (section == "objects") {
        ParseObjectGroups(&problem.objects);
      } else if (section == "init") {
        vars_ = &problem.goal_variables;
        if (!PeekWord("goal") && !PeekWord("end")) {
          do {
            const Token& at = Peek();
            Effect e = ParseEffect();
            if (e.kind != Effect::Kind::kAdd)
              Fail(at, "unsupported construct in init: expected add(Kf|Kw|Kv|Kx, ...), "
                       "not del, conditional or quantified effects");
            problem.init.push_back(std::move(e));
          } while (AcceptPunct(","));
        }
      } else if (section == "goal") {
        vars_ = &problem.goal_variables;
        problem.goal = ParseFormula();
        have_goal = true;
      } else {
        Fail(head, "expected a problem section (objects, init, goal), got '" + section + "'");
      }
    }
    ExpectWord("end");
    ExpectEnd();
    if (!have_goal) Fail(Peek(), "the problem has no goal: section");
    return problem;
  }

 private:
  // ---- token helpers ----
  const Token& Peek(std::size_t ahead = 0) const {
    return tokens_[std::min(pos_ + ahead, tokens_.size() - 1)];
  }
  const Token& Take() {
    const Token& t = tokens_[pos_];
    if (pos_ + 1 < tokens_.size()) ++pos_;
    return t;
  }
  [[noreturn]] void Fail(const Token& at, const std::string& message) const {
    throw ParseError({file_, at.line, at.column}, message);
  }
  bool PeekPunct(std::string_view p, std::size_t ahead = 0) const {
    return Peek(ahead).kind == Token::Kind::kPunct && Peek(ahead).text == p;
  }
  bool PeekWord(std::string_view w, std::size_t ahead = 0) const {
    return Peek(ahead).kind == Token::Kind::kIdent && Peek(ahead).text == w;
  }
  bool AcceptPunct(std::string_view p) {
    if (!PeekPunct(p)) return false;
    Take();
    return true;
  }
  void ExpectPunct(std::string_view p) {
    if (!PeekPunct(p)) Fail(Peek(), "expected '" + std::string(p) + "', got " + Describe(Peek()));
    Take();
  }
  void ExpectWord(std::string_view w) {
    if (!PeekWord(w)) Fail(Peek(), "expected '" + std::string(w) + "', got " + Describe(Peek()));
    Take();
  }
  std::string ExpectIdent(const std::string& what) {
    if (Peek().kind != Token::Kind::kIdent) Fail(Peek(), "expected " + what + ", got " + Describe(Peek()));
    return Take().text;
  }
  void ExpectEnd() {
    if (Peek().kind != Token::Kind::kEnd) Fail(Peek(), "expected end of file, got " + Describe(Peek()));
  }
  SourceLocation Here() const { return {file_, Peek().line, Peek().column}; }
  // A name that starts a new "names : type" group or a new section?
  bool AtSectionStart() const {
    return Peek().kind == Token::Kind::kIdent && IsSectionWord(Peek().text) &&
           (PeekPunct(":", 1) || Peek().text == "action" || Peek().text == "end");
  }

  int ExpectType() {
    const Token& t = Peek();
    const std::string name = ExpectIdent("a type name");
    const int type = dom_->FindType(name);
    if (type < 0) Fail(t, "undeclared type '" + name + "'");
    return type;
  }

  void CheckFresh(const Token& at, const std::string& name) const {
    if (dom_->FindType(name) >= 0 || dom_->FindPredicate(name) >= 0 ||
        dom_->FindFunction(name) >= 0 || dom_->FindExtern(name) >= 0)
      Fail(at, "symbol '" + name + "' is already declared");
    for (const auto& c : dom_->constants)
      if (c.name == name) Fail(at, "symbol '" + name + "' is already declared");
    if (prob_)
      for (const auto& o : prob_->objects)
        if (o.name == name) Fail(at, "symbol '" + name + "' is already declared");
  }

  // ---- declarations ----
  void ParseTypes() {
    do {
      const Token& at = Peek();
      const std::string name = ExpectIdent("a type name");
      if (dom_->FindType(name) >= 0) Fail(at, "type '" + name + "' is already declared");
      TypeDecl decl{name, -1};
      if (AcceptPunct("<")) decl.parent = ExpectType();
      dom_->types.push_back(decl);
    } while (AcceptPunct(","));
  }

  std::vector<int> ParseTypeList() {
    std::vector<int> out;
    if (AcceptPunct("(")) {
      if (!PeekPunct(")")) {
        do out.push_back(ExpectType());
        while (AcceptPunct(","));
      }
      ExpectPunct(")");
    }
    return out;
  }

  void ParsePredicates() {
    do {
      const Token& at = Peek();
      const std::string name = ExpectIdent("a predicate name");
      CheckFresh(at, name);
      dom_->predicates.push_back({name, ParseTypeList()});
    } while (AcceptPunct(","));
  }

  void ParseFunctions() {
    do {
      const Token& at = Peek();
      const std::string name = ExpectIdent("a function name");
      CheckFresh(at, name);
      FunctionDecl decl{name, ParseTypeList(), -1};
      ExpectPunct(":");
      decl.value_type = ExpectType();
      dom_->functions.push_back(decl);
    } while (AcceptPunct(","));
  }

  void ParseExterns() {
    do {
      const Token& at = Peek();
      const std::string name = ExpectIdent("an extern name");
      CheckFresh(at, name);
      ExternDecl decl{name, ParseTypeList(), -1};
      ExpectPunct(":");
      if (PeekWord("bool")) {
        Take();
      } else {
        decl.result_type = ExpectType();
      }
      dom_->externs.push_back(decl);
    } while (AcceptPunct(","));
  }

  void ParseObjectGroups(std::vector<ObjectDecl>* out) {
    while (Peek().kind == Token::Kind::kIdent && !AtSectionStart()) {
      std::vector<std::pair<Token, std::string>> names;
      do {
        const Token& at = Peek();
        names.push_back({at, ExpectIdent("an object name")});
      } while (AcceptPunct(","));
      ExpectPunct(":");
      const int type = ExpectType();
      for (auto& [at, name] : names) {
        CheckFresh(at, name);
        for (const auto& o : *out)
          if (o.name == name) Fail(at, "object '" + name + "' is already declared");
        out->push_back({name, type});
      }
    }
  }

  void ParseAction() {
    ExpectWord("action");
    ActionDecl action;
    action.where = Here();
    const Token& at = Peek();
    action.name = ExpectIdent("an action name");
    if (dom_->FindAction(action.name) >= 0) Fail(at, "action '" + action.name + "' is already declared");
    vars_ = &action.variables;
    scope_.clear();
    const bool has_list = AcceptPunct("(");  // `action name` alone has no parameters
    if (has_list && !PeekPunct(")")) {
      do {
        const Token& vt = Peek();
        if (vt.kind != Token::Kind::kVariable) Fail(vt, "expected a parameter '?name', got " + Describe(vt));
        Take();
        for (int v : scope_)
          if ((*vars_)[static_cast<std::size_t>(v)].name == vt.text)
            Fail(vt, "parameter '?" + vt.text + "' is declared twice");
        ExpectPunct(":");
        const int type = ExpectType();
        vars_->push_back({vt.text, type});
        scope_.push_back(static_cast<int>(vars_->size()) - 1);
      } while (AcceptPunct(","));
    }
    if (has_list) ExpectPunct(")");
    action.num_parameters = static_cast<int>(vars_->size());
    action.precondition.kind = Formula::Kind::kTrue;
    if (PeekWord("preconds") && PeekPunct(":", 1)) {
      Take();
      Take();
      action.precondition = ParseFormula();
    }
    if (PeekWord("effects") && PeekPunct(":", 1)) {
      Take();
      Take();
      if (!AtSectionStart()) {
        do action.effects.push_back(ParseEffect());
        while (AcceptPunct(","));
      }
    }
    dom_->actions.push_back(std::move(action));
    vars_ = nullptr;
    scope_.clear();
  }

  // ---- variables ----
  int LookupVariable(const Token& at) const {
    for (auto it = scope_.rbegin(); it != scope_.rend(); ++it)
      if ((*vars_)[static_cast<std::size_t>(*it)].name == at.text) return *it;
    Fail(at, "unbound variable '?" + at.text + "'");
  }
  int BindVariable(std::string* name_out) {
    const Token& vt = Peek();
    if (vt.kind != Token::Kind::kVariable) Fail(vt, "expected a variable '?name', got " + Describe(vt));
    Take();
    ExpectPunct(":");
    const int type = ExpectType();
    vars_->push_back({vt.text, type});
    *name_out = vt.text;
    return static_cast<int>(vars_->size()) - 1;
  }

  // ---- terms and atoms ----
  int TermType(const Term& t) const {
    switch (t.kind) {
      case Term::Kind::kVariable:
        return (*vars_)[static_cast<std::size_t>(t.index)].type;
      case Term::Kind::kObject:
        return ObjectType(t.index);
      case Term::Kind::kFunction:
        return dom_->functions[static_cast<std::size_t>(t.index)].value_type;
      case Term::Kind::kExtern:
        return dom_->externs[static_cast<std::size_t>(t.index)].result_type;
    }
    return -1;
  }
  int ObjectType(int index) const {
    const std::size_t i = static_cast<std::size_t>(index);
    if (i < dom_->constants.size()) return dom_->constants[i].type;
    return prob_->objects[i - dom_->constants.size()].type;
  }
  int FindObject(const std::string& name) const {
    for (std::size_t i = 0; i < dom_->constants.size(); ++i)
      if (dom_->constants[i].name == name) return static_cast<int>(i);
    if (prob_)
      for (std::size_t i = 0; i < prob_->objects.size(); ++i)
        if (prob_->objects[i].name == name) return static_cast<int>(dom_->constants.size() + i);
    return -1;
  }

  void CheckArguments(const Token& at, const std::string& what, const std::string& name,
                      const std::vector<int>& types, const std::vector<Term>& args,
                      const std::vector<Token>& arg_tokens) const {
    if (types.size() != args.size())
      Fail(at, what + " '" + name + "' takes " + std::to_string(types.size()) +
                   " argument(s), got " + std::to_string(args.size()));
    for (std::size_t i = 0; i < args.size(); ++i) {
      const int t = TermType(args[i]);
      if (t < 0) Fail(arg_tokens[i], "argument " + std::to_string(i + 1) + " of '" + name +
                                         "' is a truth-valued extern, expected a term of type '" +
                                         dom_->types[static_cast<std::size_t>(types[i])].name + "'");
      if (!dom_->IsSubtype(t, types[i]))
        Fail(arg_tokens[i], "type mismatch: argument " + std::to_string(i + 1) + " of " + what +
                                " '" + name + "' has type '" +
                                dom_->types[static_cast<std::size_t>(t)].name + "', expected '" +
                                dom_->types[static_cast<std::size_t>(types[i])].name + "'");
    }
  }

  std::vector<Term> ParseArguments(std::vector<Token>* tokens) {
    std::vector<Term> args;
    if (AcceptPunct("(")) {
      if (!PeekPunct(")")) {
        do {
          tokens->push_back(Peek());
          args.push_back(ParseTerm());
        } while (AcceptPunct(","));
      }
      ExpectPunct(")");
    }
    return args;
  }

  // Parses extern(name(args)) / extern*(name(args)); the 'extern' word is current.
  void ParseExternCall(int* index, bool* cached, std::vector<Term>* args) {
    Take();  // extern
    *cached = AcceptPunct("*");
    ExpectPunct("(");
    const Token& nt = Peek();
    const std::string name = ExpectIdent("an extern procedure name");
    *index = dom_->FindExtern(name);
    if (*index < 0) Fail(nt, "unknown extern '" + name + "' (declare it under externs:)");
    std::vector<Token> toks;
    *args = ParseArguments(&toks);
    CheckArguments(nt, "extern", name, dom_->externs[static_cast<std::size_t>(*index)].parameter_types,
                   *args, toks);
    ExpectPunct(")");
  }

  // An atom (predicate / truth extern) or a term; exactly one of the outputs is set.
  void ParseAtomOrTerm(Atom* atom, Term* term, bool* is_atom) {
    const Token& at = Peek();
    if (at.kind == Token::Kind::kVariable) {
      Take();
      term->kind = Term::Kind::kVariable;
      term->index = LookupVariable(at);
      *is_atom = false;
      return;
    }
    if (at.kind == Token::Kind::kNumber)
      Fail(at, "unsupported construct: numeric literal '" + at.text + "'");
    if (at.kind != Token::Kind::kIdent) Fail(at, "expected a predicate, term or extern, got " + Describe(at));
    if (at.text == "extern") {
      int index;
      bool cached;
      std::vector<Term> args;
      ParseExternCall(&index, &cached, &args);
      if (dom_->externs[static_cast<std::size_t>(index)].returns_truth()) {
        *atom = Atom{Atom::Kind::kExtern, index, cached, std::move(args)};
        *is_atom = true;
      } else {
        *term = Term{Term::Kind::kExtern, index, cached, std::move(args)};
        *is_atom = false;
      }
      return;
    }
    Take();
    const std::string name = at.text;
    if (const int p = dom_->FindPredicate(name); p >= 0) {
      std::vector<Token> toks;
      auto args = ParseArguments(&toks);
      CheckArguments(at, "predicate", name, dom_->predicates[static_cast<std::size_t>(p)].parameter_types,
                     args, toks);
      *atom = Atom{Atom::Kind::kPredicate, p, false, std::move(args)};
      *is_atom = true;
      return;
    }
    if (const int f = dom_->FindFunction(name); f >= 0) {
      std::vector<Token> toks;
      auto args = ParseArguments(&toks);
      CheckArguments(at, "function", name, dom_->functions[static_cast<std::size_t>(f)].parameter_types,
                     args, toks);
      *term = Term{Term::Kind::kFunction, f, false, std::move(args)};
      *is_atom = false;
      return;
    }
    if (const int o = FindObject(name); o >= 0) {
      if (PeekPunct("(")) Fail(Peek(), "object '" + name + "' takes no arguments");
      *term = Term{Term::Kind::kObject, o, false, {}};
      *is_atom = false;
      return;
    }
    if (dom_->FindExtern(name) >= 0)
      Fail(at, "'" + name + "' is an extern procedure: call it as extern(" + name + "(...))");
    Fail(at, "undeclared symbol '" + name + "' (expected a predicate, function, constant or object)");
  }

  Term ParseTerm() {
    const Token& at = Peek();
    Atom atom;
    Term term;
    bool is_atom = false;
    ParseAtomOrTerm(&atom, &term, &is_atom);
    if (is_atom) Fail(at, "expected a term (object, variable, function or term-valued extern), got a truth-valued atom");
    return term;
  }

  Atom MakeEquals(const Token& at, Term lhs, Term rhs) const {
    const int a = TermType(lhs), b = TermType(rhs);
    if (a >= 0 && b >= 0 && !dom_->IsSubtype(a, b) && !dom_->IsSubtype(b, a))
      Fail(at, "type mismatch in equality: '" + dom_->types[static_cast<std::size_t>(a)].name +
                   "' vs '" + dom_->types[static_cast<std::size_t>(b)].name + "'");
    Atom eq;
    eq.kind = Atom::Kind::kEquals;
    eq.args.push_back(std::move(lhs));
    eq.args.push_back(std::move(rhs));
    return eq;
  }

  // Inside K(...): '!' atom | atom | term ('=' | '!=') term.
  Formula ParseKnowBody() {
    Formula f;
    f.kind = Formula::Kind::kKnow;
    f.where = Here();
    if (AcceptPunct("!")) {
      f.positive = false;
      if (AcceptPunct("(")) {
        Formula inner = ParseKnowBody();
        ExpectPunct(")");
        inner.positive = !inner.positive;
        return inner;
      }
    }
    const Token& at = Peek();
    Atom atom;
    Term term;
    bool is_atom = false;
    ParseAtomOrTerm(&atom, &term, &is_atom);
    if (is_atom) {
      if (PeekPunct("=") || PeekPunct("!="))
        Fail(Peek(), "unsupported construct: equality between truth values");
      f.atom = std::move(atom);
      return f;
    }
    const Token& op = Peek();
    if (!PeekPunct("=") && !PeekPunct("!="))
      Fail(op, "expected '=' or '!=' after the term in K(...), got " + Describe(op));
    Take();
    if (op.text == "!=") f.positive = !f.positive;
    Term rhs = ParseTerm();
    f.atom = MakeEquals(at, std::move(term), std::move(rhs));
    return f;
  }

  // ---- formulas ----
  Formula ParseFormula() {
    Formula first = ParseConjunction();
    if (!PeekPunct("|")) return first;
    Formula f;
    f.kind = Formula::Kind::kOr;
    f.where = first.where;
    f.children.push_back(std::move(first));
    while (AcceptPunct("|")) f.children.push_back(ParseConjunction());
    return f;
  }
  Formula ParseConjunction() {
    Formula first = ParseUnary();
    if (!PeekPunct("&")) return first;
    Formula f;
    f.kind = Formula::Kind::kAnd;
    f.where = first.where;
    f.children.push_back(std::move(first));
    while (AcceptPunct("&")) f.children.push_back(ParseUnary());
    return f;
  }
  Formula ParseUnary() {
    Formula f;
    f.where = Here();
    const Token& at = Peek();
    if (AcceptPunct("!")) {
      f.kind = Formula::Kind::kNot;
      f.children.push_back(ParseUnary());
      return f;
    }
    if (AcceptPunct("(")) {
      Formula inner = ParseFormula();
      ExpectPunct(")");
      return inner;
    }
    if (at.kind != Token::Kind::kIdent)
      Fail(at, "expected a knowledge query (K, Kw, Kv, forallK, existsK, true), got " + Describe(at));
    const std::string& w = at.text;
    if (w == "true" || w == "false") {
      Take();
      f.kind = w == "true" ? Formula::Kind::kTrue : Formula::Kind::kFalse;
      return f;
    }
    if (w == "forallK" || w == "existsK") {
      Take();
      f.kind = w == "forallK" ? Formula::Kind::kForall : Formula::Kind::kExists;
      ExpectPunct("(");
      std::string name;
      f.variable = BindVariable(&name);
      f.type = (*vars_)[static_cast<std::size_t>(f.variable)].type;
      ExpectPunct(")");
      scope_.push_back(f.variable);
      f.children.push_back(ParseUnary());
      scope_.pop_back();
      return f;
    }
    if (w == "K") {
      Take();
      ExpectPunct("(");
      Formula k = ParseKnowBody();
      ExpectPunct(")");
      return k;
    }
    if (w == "Kw") {
      Take();
      ExpectPunct("(");
      const Token& t = Peek();
      Atom atom;
      Term term;
      bool is_atom = false;
      ParseAtomOrTerm(&atom, &term, &is_atom);
      if (!is_atom) Fail(t, "expected an atom in Kw(...), got a term (use Kv(term) for values)");
      ExpectPunct(")");
      f.kind = Formula::Kind::kKnowWhether;
      f.atom = std::move(atom);
      return f;
    }
    if (w == "Kv") {
      Take();
      ExpectPunct("(");
      f.kind = Formula::Kind::kKnowValue;
      f.term = ParseTerm();
      ExpectPunct(")");
      return f;
    }
    Fail(at, "expected a knowledge query (K, Kw, Kv, forallK, existsK, true), got " + Describe(at));
  }

  // ---- effects ----
  Database ExpectDatabase() {
    const Token& at = Peek();
    const std::string w = ExpectIdent("a database (Kf, Kw, Kv, Kx)");
    if (w == "Kf" || w == "K_f") return Database::kKf;
    if (w == "Kw" || w == "K_w") return Database::kKw;
    if (w == "Kv" || w == "K_v") return Database::kKv;
    if (w == "Kx" || w == "K_x") return Database::kKx;
    Fail(at, "expected a database (Kf, Kw, Kv, Kx), got '" + w + "'");
  }

  Atom ExpectPredicateAtom(const std::string& context) {
    const Token& at = Peek();
    Atom atom;
    Term term;
    bool is_atom = false;
    ParseAtomOrTerm(&atom, &term, &is_atom);
    if (!is_atom || atom.kind != Atom::Kind::kPredicate)
      Fail(at, "expected a predicate atom in " + context);
    return atom;
  }

  Effect ParseEffect() {
    Effect e;
    e.where = Here();
    const Token& at = Peek();
    if (PeekWord("add") || PeekWord("del")) {
      e.kind = at.text == "add" ? Effect::Kind::kAdd : Effect::Kind::kDel;
      Take();
      ExpectPunct("(");
      e.database = ExpectDatabase();
      ExpectPunct(",");
      switch (e.database) {
        case Database::kKf: {
          if (AcceptPunct("!")) {
            e.positive = false;
            e.atom = ExpectPredicateAtom("Kf");
            break;
          }
          const Token& lt = Peek();
          Atom atom;
          Term term;
          bool is_atom = false;
          ParseAtomOrTerm(&atom, &term, &is_atom);
          if (is_atom) {
            if (atom.kind != Atom::Kind::kPredicate)
              Fail(lt, "unsupported construct: an extern call cannot be added to or deleted from Kf");
            e.atom = std::move(atom);
            break;
          }
          ExpectPunct("=");
          Term rhs = ParseTerm();
          // Normalise so the function term is on the left.
          if (term.kind != Term::Kind::kFunction) std::swap(term, rhs);
          if (term.kind != Term::Kind::kFunction)
            Fail(lt, "expected a function term on one side of '=' in Kf");
          e.atom = MakeEquals(lt, std::move(term), std::move(rhs));
          break;
        }
        case Database::kKw:
          e.atom = ExpectPredicateAtom("Kw");
          break;
        case Database::kKv: {
          const Token& tt = Peek();
          e.term = ParseTerm();
          if (e.term.kind != Term::Kind::kFunction) Fail(tt, "expected a function term in Kv");
          break;
        }
        case Database::kKx: {
          ExpectWord("oneof");
          ExpectPunct("(");
          do e.oneof.push_back(ExpectPredicateAtom("oneof"));
          while (AcceptPunct(","));
          ExpectPunct(")");
          if (e.oneof.size() < 2) Fail(at, "oneof(...) needs at least two atoms");
          break;
        }
      }
      ExpectPunct(")");
      return e;
    }
    if (PeekWord("forallK")) {
      Take();
      e.kind = Effect::Kind::kForall;
      ExpectPunct("(");
      std::string name;
      e.variable = BindVariable(&name);
      e.type = (*vars_)[static_cast<std::size_t>(e.variable)].type;
      ExpectPunct(")");
      scope_.push_back(e.variable);
      e.children.push_back(ParseEffect());
      scope_.pop_back();
      return e;
    }
    if (at.kind == Token::Kind::kIdent && at.text != "K" && at.text != "Kw" && at.text != "Kv" &&
        at.text != "existsK" && at.text != "true" && at.text != "false")
      Fail(at, "expected an effect (add(...), del(...), forallK(...) effect, or "
               "condition => effect), got " + Describe(at));
    e.kind = Effect::Kind::kWhen;
    e.condition = ParseFormula();
    ExpectPunct("=>");
    e.children.push_back(ParseEffect());
    return e;
  }

  std::string file_;
  std::vector<Token> tokens_;
  std::size_t pos_ = 0;
  Domain* dom_ = nullptr;
  Problem* prob_ = nullptr;
  std::vector<VariableDecl>* vars_ = nullptr;
  std::vector<int> scope_;
};

}  // namespace

std::shared_ptr<const Domain> ParseDomain(std::string_view text, std::string_view filename) {
  return KabParser(text, filename).ParseDomainFile();
}

Problem ParseProblem(std::string_view text, std::string_view filename, const Domain& domain) {
  return KabParser(text, filename).ParseProblemFile(domain);
}

Task ParseTask(std::string_view domain_text, std::string_view domain_filename,
               std::string_view problem_text, std::string_view problem_filename) {
  Task task;
  task.domain = ParseDomain(domain_text, domain_filename);
  task.problem = ParseProblem(problem_text, problem_filename, *task.domain);
  return task;
}

Task LoadTask(const std::string& domain_path, const std::string& problem_path) {
  const std::string d = ReadFile(domain_path);
  const std::string p = ReadFile(problem_path);
  const bool pddl = d.find("(define") != std::string::npos;
  if (pddl) return ParseContingentPddl(d, domain_path, p, problem_path);
  return ParseTask(d, domain_path, p, problem_path);
}

}  // namespace kaboum::planner
