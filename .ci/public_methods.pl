#!/usr/bin/env perl
# Class size: counts the public member functions of every class and struct defined in the given
# C++ files and lists each one that has more than --max (default 20). A public method is a
# member function declared or defined under public access (a struct's default), static or not,
# virtual or not, operators included, each overload counted; constructors, destructors,
# deleted functions, friends, nested types and data members are not.
# Usage: .ci/public_methods.pl [--max=N] [--pending=LIST] FILE...   (exit 0 = none too big,
# 1 = listed). LIST names classes written before the check, one "path class" a line, that may
# still exceed the limit until they are split; a listed class within the limit is reported
# too, so the list only shrinks.
# A textual parser, not a compiler: comments, strings, raw strings and preprocessor lines are
# dropped first, then braces, semicolons and access labels are followed per nesting level.
use strict;
use warnings;

my $max = 20;
my %pending;
while (@ARGV && $ARGV[0] =~ /^--(max|pending)=(.*)$/) {
  shift @ARGV;
  if ($1 eq 'max') { $max = $2; next; }
  open my $list, '<', $2 or die "$2: $!\n";
  while (<$list>) {
    next if /^\s*(#|$)/;
    my ($path, $class) = split ' ';
    $pending{"$path $class"} = 1;
  }
  close $list;
}
my $status = 0;

# Blanks what is not code, keeping every newline so line numbers stay right.
sub strip {
  my ($s) = @_;
  my $keep_lines = sub { my $t = shift; $t =~ tr/\n//cd; return " $t"; };
  $s =~ s{ ((?<![\w])(?:u8|u|U|L)?R"([^(\s]{0,16})\(.*?\)\2")
         | ("(?:\\.|[^"\\\n])*")
         | ('(?:\\.|[^'\\\n])*')
         | (//[^\n]*)
         | (/\*.*?\*/) }
         { defined $1 ? '""' . $keep_lines->($1)
         : defined $3 ? '""'
         : defined $4 ? "' '"
         : $keep_lines->($+) }gsxe;
  $s =~ s{^([ \t]*\#(?:[^\n]*\\\n)*[^\n]*)}{$keep_lines->($1)}gme;
  return $s;
}

# Removes a leading `template <...>` (balanced angle brackets).
sub drop_template {
  my ($t) = @_;
  while ($t =~ /^\s*template\s*</) {
    my $i = index($t, '<');
    my $depth = 0;
    my $j = $i;
    for (; $j < length $t; ++$j) {
      my $c = substr($t, $j, 1);
      ++$depth if $c eq '<';
      if ($c eq '>') { --$depth; last if $depth == 0; }
    }
    $t = substr($t, $j + 1);
  }
  $t =~ s/^\s+//;
  return $t;
}

# The text of a declaration before its first '(' outside angle brackets, or undef.
sub before_paren {
  my ($t) = @_;
  my $depth = 0;
  for my $j (0 .. length($t) - 1) {
    my $c = substr($t, $j, 1);
    if ($c eq '<') { ++$depth; }
    elsif ($c eq '>') { --$depth if $depth > 0; }
    elsif ($c eq '(' && $depth == 0) { return substr($t, 0, $j); }
  }
  return undef;
}

# The name of the member function a class-level declaration declares, or undef.
sub method_name {
  my ($stmt, $class) = @_;
  my $t = $stmt;
  $t =~ s/\s+/ /g;
  $t =~ s/^ //;
  return undef if $t eq '';
  return undef if $t =~ /^(using|typedef|friend|static_assert|enum|class|struct|union|namespace)\b/;
  $t = drop_template($t);
  return undef if $t =~ /^(friend|class|struct|union)\b/;
  return undef if $t =~ /=\s*delete\s*;?\s*$/;
  $t =~ s/\[\[.*?\]\]//g;
  if ($t =~ /\boperator\b\s*(\(\)|[^(\s]*)/) {
    my $op = $1;
    return defined before_paren($t) ? "operator$op" : undef;
  }
  my $pre = before_paren($t);
  return undef unless defined $pre;
  return undef if $pre =~ /[={]/;  # a data member initialised by a call
  return undef unless $pre =~ /^(.*?)(~?\w+)\s*$/s;
  my ($type, $name) = ($1, $2);
  return undef if $name =~ /^~/;
  (my $short = $class) =~ s/.*:://;
  return undef if $name eq $short;                     # a constructor
  $type =~ s/\b(explicit|inline|constexpr|consteval|virtual|static)\b//g;
  return undef if $type !~ /\w/;                        # no return type: a macro call
  return $name;
}

sub class_name {
  my ($t) = @_;
  $t =~ s/\s+/ /g;
  $t =~ s/(?<!:):(?!:).*$//;  # the base clause
  $t =~ s/<.*>//;             # template arguments of a specialisation
  $t =~ s/\b(final|alignas\s*\(.*?\))\s*//g;
  $t =~ s/\s+$//;
  return $t =~ /(?:class|struct|union)\b.*?([\w:]+)$/ && $1 !~ /^(class|struct|union)$/ ? $1 : '';
}

for my $file (@ARGV) {
  open my $fh, '<', $file or die "$file: $!\n";
  my $src = do { local $/; <$fh> };
  close $fh;
  $src = strip($src);
  my $line = 1;
  # Nesting levels: kind (class, other, paren = a brace inside parentheses), the statement
  # text so far, open parentheses; for classes: name, access, line, public methods.
  my @stack = ({kind => 'other', stmt => '', paren => 0});
  my @found;
  my $finish = sub {  # the statement of the top level ends (at ';' or a body's '{')
    my $top = $stack[-1];
    if ($top->{kind} eq 'class' && $top->{access} eq 'public') {
      my $name = method_name($top->{stmt}, $top->{name});
      push @{$top->{methods}}, $name if defined $name;
    }
    $top->{stmt} = '';
    $top->{paren} = 0;
  };
  while ($src =~ /\G([^{};():\n]+|.|\n)/gs) {
    my $tok = $1;
    my $top = $stack[-1];
    if ($tok eq "\n") { ++$line; $top->{stmt} .= ' '; next; }
    if ($tok eq '(') { ++$top->{paren}; $top->{stmt} .= $tok; next; }
    if ($tok eq ')') { --$top->{paren} if $top->{paren} > 0; $top->{stmt} .= $tok; next; }
    if ($tok eq ':') {
      $top->{stmt} .= $tok;
      if ($top->{kind} eq 'class' && $top->{stmt} =~ /^\s*(public|protected|private)\s*:$/ &&
          substr($src, pos($src), 1) ne ':') {
        $top->{access} = $1;
        $top->{stmt} = '';
      }
      next;
    }
    if ($tok eq ';') {
      if ($top->{paren} > 0) { $top->{stmt} .= $tok; next; }
      $finish->();
      next;
    }
    if ($tok eq '{') {
      if ($top->{paren} > 0) { push @stack, {kind => 'paren', stmt => '', paren => 0}; next; }
      my $head = drop_template($top->{stmt} =~ s/\s+/ /gr);
      if ($head =~ /^(?:\[\[.*?\]\]\s*)?(class|struct|union)\b/ && $head !~ /\(/) {
        my $kind = $1;
        $top->{stmt} = '';
        push @stack, {kind => 'class', stmt => '', paren => 0, name => class_name($head) || '(anonymous)',
                      access => $kind eq 'class' ? 'private' : 'public', line => $line, methods => []};
        next;
      }
      $finish->();
      push @stack, {kind => 'other', stmt => '', paren => 0};
      next;
    }
    if ($tok eq '}') {
      if (@stack > 1) {
        my $done = pop @stack;
        push @found, $done if $done->{kind} eq 'class';
      }
      next;
    }
    $top->{stmt} .= $tok;
  }
  for my $c (@found) {
    my $n = scalar @{$c->{methods}};
    my $listed = delete $pending{"$file $c->{name}"};
    if ($listed && $n <= $max) {
      print "$file:$c->{line}: class '$c->{name}' has $n public methods: remove it from the pending list\n";
      $status = 1;
    }
    next if $n <= $max || $listed;
    my (%seen, @names);
    for (@{$c->{methods}}) { push @names, $_ unless $seen{$_}++; }
    print "$file:$c->{line}: class '$c->{name}' has $n public methods (at most $max): @names\n";
    $status = 1;
  }
}
# A listed class that is not found any more (renamed, moved, deleted) leaves the list too.
for (sort keys %pending) {
  my ($path) = split ' ';
  next if -e $path && !grep { $_ eq $path } @ARGV;  # a file this run did not read
  print "$_: listed as pending but not found: remove it from the pending list\n";
  $status = 1;
}
exit $status;
