amlc:
  alpah1: x
